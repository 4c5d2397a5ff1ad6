# Nominal description of the rig, used by the capture sequencer to plan the grid (DESIGN.md §2).
# Data-sheet values and rough mounting only: never the truth (config/sim_world.yaml is the truth
# the simulation uses; the sequencer does not read it). Units: metres unless a key's name says
# otherwise (_mm, _um, _deg, _px). Rotations are rpy_deg = [roll about x, pitch about y, yaw about z]
# in degrees, composed R = Rz(yaw) · Ry(pitch) · Rx(roll) (the ROS convention).

cameras:                          # one entry per camera node; the key is the node's namespace (/cam0/...)
  cam0:
    image_width: 1920             # image size, pixels
    image_height: 1080
    focal_length_mm: 3.6          # lens focal length from the data sheet
    pixel_size_um: 3.0            # sensor pixel pitch from the data sheet (square pixels)
    trigger: true                 # true: the node serves /cam0/capture; false: free-running, the
                                  # sequencer takes the first frame stamped after the settle stamp
    # trigger_service: /cam0/trigger  # with trigger: false, a vendor driver's std_srvs/Trigger service
    #                               # fired before that wait (or trigger_topic: a std_msgs/Empty topic)
    T_platform_camera:            # rough pose of the optical frame on the platform (maps camera -> platform)
      translation_m: [0.0, 0.0, 0.0]  # to a centimetre if you can: a continuous plan's predicted translation
                                      # sigma grows with the camera's distance from the axes (the paired
                                      # angles' error acts through it); at zero here it is up to 1.4x off
                                      # for a camera 6 cm away (docs/results.md, "The continuous sweep")
      rpy_deg: [0.0, 0.0, 0.0]    # cam0 looks along the platform's +Z
  cam1:
    image_width: 1920
    image_height: 1080
    focal_length_mm: 3.6
    pixel_size_um: 3.0
    trigger: true
    T_platform_camera:
      translation_m: [-0.088, -0.0005, -0.019]   # about (-88, -0.5, -19) mm from cam0 (the paper's rig)
      rpy_deg: [0.0, 31.0, 0.0]                  # turned about 31 deg about its y axis

board:
  inner_corners: [9, 6]           # inner corners: columns (along board x), rows (along board y)
  square_size_m: 0.05             # side of one square
  placements:                     # board placements, one plan segment each, swept in this order
    - name: board0                # placement name, recorded with every capture
      distance_m: 0.9             # board centre on the base +Z axis at this distance, board axes
                                  # parallel to the base axes (x right, y down, facing the rig);
                                  # alternatively give pose: {translation_m: [...], rpy_deg: [...]}
                                  # = T_base_board of the board's corner (0, 0)
      prompt: ""                  # message shown to the operator before this segment ("" = none;
                                  # the first segment never pauses)

boards:                           # the boards the lab owns: --plan best (plan_sweep --minutes) chooses where to
                                  # place which (optional; without it, the board above). Keys as the solver's
                                  # board keys (config/solver.yaml; the core's board_yaml.h)
  - name: checker_9x6             # board name (used in placement names and the operator's instructions)
    inner_corners: [9, 6]         # checkerboard: inner corners [columns, rows]
    square_size: 0.05             # side of one square (m)
  - name: charuco_a0              # an A0-size ChArUco board (1.15 x 0.80 m), seen in part up to the image corners
    type: charuco                 # checkerboard (default), charuco or aprilgrid
    squares: [23, 16]             # squares along x, y
    square_size: 0.05             # side of one square (m)
    marker_size: 0.0375           # side of one marker (m)
    dictionary: DICT_5X5_1000     # OpenCV predefined dictionary

turntable:
  soft_limits_deg:                # the driver's soft limits; planned poses stay inside them
    outer: [-90.0, 90.0]          # outer axis (about base Y), [min, max] (config/turntable.yaml: joints.outer)
    inner: [-60.0, 60.0]          # inner axis (about platform X), [min, max] (config/turntable.yaml: joints.inner)
  step_deg: 3.0                   # lattice step of both axes
  encoder_sigma_arcsec: 1.0       # 1-sigma noise of an image's angles (0 = none): the solve takes them as exact, so
                                  # the predictions add its effect. The data sheet's per-sample noise is pessimistic:
                                  # the pairing averages a window of samples; the preflight measures that mean's noise

planning:
  paper_grid: [4, 4]              # paper plan: poses per camera along [outer, inner]
  margin_px: 60.0                 # every inner corner must lie this far inside the image (nominal model) for a
                                  # pose to count; absorbs the nominal model's errors (focal length, mount)
  coverage_cells: [8, 6]          # coverage check: image split into [columns, rows] cells; each must
                                  # receive at least one observed corner
  coverage_select: all            # coverage plan: "all" = every valid lattice pose in the reachable range
                                  # (best accuracy), "greedy" = fewest poses that still cover every cell
  search_range_deg: 60.0          # coverage plan: lattice searched up to this far from the centred pose
  corner_sigma_px: 0.02           # assumed corner noise of the predictions (px, 1-sigma per coordinate): the
                                  # detection's measured noise on the sim's renders (benchmark_core: 0.009-0.024 px
                                  # RMS, checkerboard and ChArUco); --corner-sigma-px overrides it
  best:                           # --plan best / plan_sweep --minutes: the best plan within a time budget
    distances_m: [0.5, 0.7, 0.9, 1.2]  # board centre distances in front of a camera that the search tries
    facing: []                    # cameras a board may stand in front of ([] = every camera)
    operator_s: 60.0              # operator's time per placement change (s); --operator-seconds overrides it
    max_velocity_deg_s: 10.0      # turntable time model: speed (config/turntable.yaml joints.*.max_velocity_deg_s)
    acceleration_deg_s2: 20.0     # ... acceleration of the trapezoidal profile
    settle_s: 0.7                 # ... settling after each move (dwell and ringing), s
    exposure_s: 0.3               # ... exposure and image delivery per pose, s
    min_corners: 8                # a partial view (ChArUco, AprilGrid) counts with this many corners (detection.min_corners)
    partial_step_deg: 6.0         # lattice step for boards seen in part (their views change slowly with the angles)
    placement_shift_m: 0.01       # how far from the instruction an operator puts a board (1-sigma per axis, m) ...
    placement_tilt_deg: 1.0       # ... and turns it (deg): a board that must be seen whole keeps that much more margin
    max_placements: 6             # placements the search may choose at most
    target_rotation_arcsec: 5.0   # the goal (1-sigma per axis, camera to camera): weighs rotation against
    target_translation_mm: 0.02   # translation in the search's score and is reported met or not
  continuous:                     # --plan continuous, and --minutes' continuous version: the turntable sweeps the lattice's
                                  # rows at constant speed while the free-running cameras stream (issue 32)
    lattice: paper                # the stop-and-go lattice swept: paper (4 x 4 per camera) or coverage; --continuous-lattice
    frame_rate_hz: 30.0           # the cameras' frame rate: a frame every 1 / frame_rate along each row's useful span
    exposure_s: 0.002             # their exposure time (the pairing takes the angles at its midpoint)
    max_blur_px: 1.0              # the speed keeps every corner's motion during one exposure within this (px; about focal
                                  # length x angular speed x exposure): the blur today's corner sigma carries (`rosrun
                                  # rig_sim motion_blur_study`); planning.best.max_velocity_deg_s caps the speed too
    joint_state_rate_hz: 100.0    # the turntable's joint-state rate (config/turntable.yaml rate_hz)
    encoder_noise_arcsec: 1.0     # 1-sigma noise of ONE joint state's angle (config/solver.yaml pairing.encoder_noise_arcsec):
                                  # the prediction carries it through the pairing's fit to every image, correlated
    moving_window_s: 0.2          # the pairing's fit window (config/solver.yaml pairing.moving_window): also sets the run-up
    detect_fps: 0.0               # frames per second the live node detects in all (it skips the rest evenly); the
                                  # prediction uses only those. 0 = every frame (offline, calibrate_bag)
