# The simulated world with several board placements (issue 10): the same turntable and cameras as
# config/sim_world.yaml, and seven placements of the 9x6 board of 50 mm squares: one at 0.9 m
# (mid), two depths (near 0.6 m, far 1.2 m), and the four of two depths x ±30° yaw. Each
# placement's board centre is on the base +Z axis. Used by rig_sim's placements_benchmark and the
# sim operator (rosrun rig_camera sim_board_operator), which moves the board between segments.
seed: 1                          # random seed of encoder noise and image noise

turntable:
  non_orthogonality_arcsec: 20.0 # true rotation of the inner axis about Z (axis non-orthogonality)
  axis_offset_mm: 0.2            # true offset between the two axes along Z
  outer_scale: 0.0               # true relative encoder scale error, outer axis
  inner_scale: 0.0               # true relative encoder scale error, inner axis
  encoder_noise_arcsec: 1.0      # 1-sigma noise of each reported encoder angle

# Board placements (instead of config/sim_world.yaml's single `board:`): each a named board with
# its own size and true pose; `placements_up` names those standing at the start (a board moved
# between segments: one at a time; several boards standing at once: several, rendered in the same
# frame). The sim camera nodes follow /sim/board_placements (std_msgs/String, names comma-separated).
# Board frame as in config/sim_world.yaml: corner (r, c) at (c·s, r·s, 0), z away from the cameras.
placements:
  - name: mid                    # placement name (as the sequencer's segments / calibration.yaml's placements)
    inner_corners: [9, 6]        # inner corners (cols, rows)
    square_size: 0.05            # side of one square (m)
    margin: 0.03                 # white border around the squares (m); optional, default 0.03
    T_base_board:                # true pose of the board in turntable_base (T_B_W), origin corner
      translation: [-0.2, -0.125, 0.9]  # board centre at (0, 0, 0.9)
      rpy_deg: [0.0, 0.0, 0.0]   # roll, pitch, yaw (deg), R = Rz(yaw)·Ry(pitch)·Rx(roll)
  - name: near                   # 0.6 m, facing the rig
    inner_corners: [9, 6]        # inner corners (cols, rows)
    square_size: 0.05            # side of one square (m)
    T_base_board:                # true pose (T_B_W)
      translation: [-0.2, -0.125, 0.6]  # board centre at (0, 0, 0.6)
      rpy_deg: [0.0, 0.0, 0.0]   # roll, pitch, yaw (deg)
  - name: far                    # 1.2 m, facing the rig
    inner_corners: [9, 6]        # inner corners (cols, rows)
    square_size: 0.05            # side of one square (m)
    T_base_board:                # true pose (T_B_W)
      translation: [-0.2, -0.125, 1.2]  # board centre at (0, 0, 1.2)
      rpy_deg: [0.0, 0.0, 0.0]   # roll, pitch, yaw (deg)
  - name: near_left              # 0.6 m, turned +30° about the base Y (vertical) axis
    inner_corners: [9, 6]        # inner corners (cols, rows)
    square_size: 0.05            # side of one square (m)
    T_base_board:                # true pose (T_B_W)
      translation: [-0.17321, -0.125, 0.7]  # board centre at (0, 0, 0.6)
      rpy_deg: [0.0, 30.0, 0.0]  # roll, pitch, yaw (deg): +30° about base Y
  - name: near_right             # 0.6 m, turned -30° about the base Y axis
    inner_corners: [9, 6]        # inner corners (cols, rows)
    square_size: 0.05            # side of one square (m)
    T_base_board:                # true pose (T_B_W)
      translation: [-0.17321, -0.125, 0.5]  # board centre at (0, 0, 0.6)
      rpy_deg: [0.0, -30.0, 0.0] # roll, pitch, yaw (deg): -30° about base Y
  - name: far_left               # 1.2 m, turned +30° about the base Y axis
    inner_corners: [9, 6]        # inner corners (cols, rows)
    square_size: 0.05            # side of one square (m)
    T_base_board:                # true pose (T_B_W)
      translation: [-0.17321, -0.125, 1.3]  # board centre at (0, 0, 1.2)
      rpy_deg: [0.0, 30.0, 0.0]  # roll, pitch, yaw (deg)
  - name: far_right              # 1.2 m, turned -30° about the base Y axis
    inner_corners: [9, 6]        # inner corners (cols, rows)
    square_size: 0.05            # side of one square (m)
    T_base_board:                # true pose (T_B_W)
      translation: [-0.17321, -0.125, 1.1]  # board centre at (0, 0, 1.2)
      rpy_deg: [0.0, -30.0, 0.0] # roll, pitch, yaw (deg)
placements_up: [near]            # placements standing at the start (the sequencer's first segment)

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
