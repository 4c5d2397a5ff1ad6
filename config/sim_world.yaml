# The simulated world: the truth that the sim turntable and the sim cameras share (DESIGN.md §3).
# Defaults are the paper's rig (Xu et al. 2019), with k3 = -0.05 so the lens does not fold back.
# Units: metres, radians unless a key's name says otherwise (_deg, _arcsec, _mm).
seed: 1                          # random seed of encoder noise and image noise

turntable:
  non_orthogonality_arcsec: 20.0 # true rotation of the inner axis about Z (axis non-orthogonality)
  axis_offset_mm: 0.2            # true offset between the two axes along Z
  outer_scale: 0.0               # true relative encoder scale error, outer axis
  inner_scale: 0.0               # true relative encoder scale error, inner axis
  encoder_noise_arcsec: 1.0      # 1-sigma noise of each reported encoder angle

# The checkerboard, standing still in front of the turntable. Board frame W: corner (row r, col c)
# at (c·s, r·s, 0); x along the rows of corners (to the right as cam0 sees it at zero angles),
# y down, z away from the cameras. The squares span x ∈ [-s, cols·s], y ∈ [-s, rows·s]; the square
# at the origin corner's upper left is black.
board:
  inner_corners: [9, 6]          # inner corners (cols, rows): 10 x 7 squares, 50 x 35 cm
  square_size: 0.05              # side of one square (m)
  margin: 0.03                   # width of the white border around the squares (m)
  T_base_board:                  # true pose of the board in turntable_base (T_B_W)
    translation: [-0.19878, -0.12672, 0.89258]  # origin corner (m); puts the board centre at (0, 0, 0.9)
    rpy_deg: [1.0, -1.5, 0.5]    # roll, pitch, yaw (deg), R = Rz(yaw)·Ry(pitch)·Rx(roll)

# The simulated cameras: the true intrinsics, lens distortion, mounting on the platform and sensor
# model. The loader refuses a camera whose distortion folds back inside its image (the paper's
# k3 = -0.09 with these k1, k2 does, about 960 px from the centre; k3 = -0.05 does not).
cameras:
  - name: cam0                   # camera name: the node serves /cam0/...; optical frame cam0
    width: 1920                  # image width (px)
    height: 1080                 # image height (px)
    fx: 1254.3                   # focal length along x (px): 3.6 mm lens / 3 µm pixels ≈ 1200-1255
    fy: 1255.1                   # focal length along y (px)
    cx: 963.2                    # principal point x (px, pixel centres at integers)
    cy: 538.7                    # principal point y (px)
    distortion: [-0.41, 0.24, 0.0006, -0.0004, -0.05]  # plumb_bob [k1, k2, p1, p2, k3]
    T_platform_camera:           # true mount of the camera on turntable_platform (T_P_C)
      translation: [0.032, -0.018, 0.045]  # optical centre in the platform frame (m), near the axes
      rpy_deg: [0.4, -0.3, 0.2]  # roll, pitch, yaw (deg); ~0 = looking along platform +Z
    image:                       # sensor model of the rendered frames
      noise_sigma: 1.5           # additive Gaussian noise, 1-sigma (DN of 8 bits)
      blur_sigma: 0.6            # Gaussian optical blur, 1-sigma (px); 0 = none
      vignetting: 0.25           # signal fall-off at the farthest corner: gain = 1 - v·(r/r_corner)²
      black_level: 20            # DN of a black square
      white_level: 225           # DN of a white square at the image centre
      background_level: 0.45     # reflectance of the grey background, 0 (black) to 1 (white)
      supersampling: 8           # samples per side on pixels across the board's outline (1 to 32); the print is integrated exactly
      exposure_s: 0.0            # exposure time (s) integrated over the turntable's motion (motion blur); 0 = an instant (optional, default 0)
      rolling_shutter_line_delay_us: 0.0  # rolling shutter: row r exposed r x this (µs) after row 0; 0 = global shutter (optional, default 0)
  - name: cam1                   # second camera: turned ~31° about its y axis, ~(-88, -0.5, -19) mm from cam0
    width: 1920                  # image width (px)
    height: 1080                 # image height (px)
    fx: 1256.8                   # focal length along x (px)
    fy: 1256.1                   # focal length along y (px)
    cx: 957.4                    # principal point x (px)
    cy: 542.0                    # principal point y (px)
    distortion: [-0.405, 0.236, -0.0005, 0.0007, -0.048]  # plumb_bob [k1, k2, p1, p2, k3]
    T_platform_camera:           # T_P_C1 = T_P_C0 · [RotY(31°) | (-0.088, -0.0005, -0.019) m]
      translation: [-0.055897, -0.018674, 0.025536]  # optical centre in the platform frame (m)
      rpy_deg: [0.46519, 30.69916, 0.43959]          # roll, pitch, yaw (deg)
    image:                       # sensor model (see cam0)
      noise_sigma: 1.5           # additive Gaussian noise, 1-sigma (DN)
      blur_sigma: 0.6            # Gaussian optical blur, 1-sigma (px)
      vignetting: 0.25           # signal fall-off at the farthest corner
      black_level: 20            # DN of a black square
      white_level: 225           # DN of a white square at the image centre
      background_level: 0.45     # reflectance of the grey background
      supersampling: 8           # samples per side on outline pixels
      exposure_s: 0.0            # exposure time (s) over the motion; 0 = an instant
      rolling_shutter_line_delay_us: 0.0  # µs per row of a rolling shutter; 0 = global shutter
