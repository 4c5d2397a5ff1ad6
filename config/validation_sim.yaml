# The paper's validation (Xu et al. 2019, Tables 2 and 3) re-run in simulation (issue 6); read by
# `rosrun calibration_validation paper_validation` together with config/sim_world.yaml (the true
# cameras, mounts, board and turntable). World frame: z up, metres, radians unless the key says _deg.
seed: 6                            # random seed of every noise draw of the experiment

turntable_calibration:             # the calibration under test, by the core's calibrate()
  grid: coverage                   # coverage: lattice of step_deg over ±half_range_deg around each
                                   #   camera's centred pose; paper: 4x4 poses per camera at step_deg
  step_deg: 3.0                    # lattice step of both axes (deg)
  half_range_deg: [24.0, 12.0]     # coverage grid half range (outer, inner) around the centre (deg)
  margin_px: 10.0                  # a pose is used when every board corner is this far inside the image
  corner_noise_px: 0.07            # 1-sigma of a detected checkerboard corner (px, each coordinate)
  init_with_calibrate_camera: true # initial intrinsics by cv::calibrateCamera (most of the run time;
                                   #   from the data sheet alone the solve ends in a degenerate minimum)
  # The true encoder noise and turntable imperfections come from sim_world.yaml.

control_field:                     # the large-space control field (paper: 5 x 5 x 3 m, 0.1 mm)
  frame_id: world                  # frame of the field (the positioning's world frame)
  volume_min: [-2.5, 0.0, 0.0]     # lower corner of the volume holding the points (m)
  volume_max: [2.5, 5.0, 3.0]      # upper corner (m): 5 m wide, 5 m deep, 3 m high
  num_points: 400                  # number of control points (ids 1..num_points)
  catalogue_sigma_m: 0.0001        # 1-sigma error of each measured coordinate (photogrammetry)
  centre_noise_px: 0.08            # 1-sigma of a detected target centre in an image (px)
  min_depth_m: 1.0                 # targets nearer to a camera than this are not detected
  image_margin_px: 5.0             # targets this close to the image border are not detected
  calibration_poses: 8             # rig poses of the control-field calibration (averaged)
  calibration_spread: [0.6, 10.0]  # those poses: x from -a to +a (m) along the rail, yaw ±b (deg)

rail:                              # the linear rail carrying the rig (Table 3)
  origin: [-0.5, -0.4, 1.5]        # true rig origin (cam0 optical centre) at the first position (m)
  direction: [1.0, 0.0, 0.0]       # travel direction in the world (normalised by the tool)
  step_m: 0.2                      # move between positions (m)
  moves: 5                         # number of moves (positions = moves + 1)
  rig_rpy_deg: [-90.0, 0.0, 0.0]   # rig (cam0 optical) orientation: looking along +y, image down = -z
  turn_yaw_deg: [0.0, 4.0, -3.0, 6.0, -5.0, 8.0]  # run 2: rig yaw about world z at each position,
                                   #   about the rig origin (so the origin stays on the rail)
  frames_per_position: 10          # image sets averaged at each rail position (mean pose; the rig stands still)
  monte_carlo_trials: 50           # repetitions of the positioning noise for the summary line
