# Solver configuration: read by the calibration node (~config) and by calibrate_bag (--config).
# Only board, turntable and cameras are needed; every other key is optional with the default shown.
board:
  inner_corners: [9, 6]          # inner corners [columns, rows]; one even and one odd count
  square_size: 0.05              # side of one square (m)
  name: board0                   # name of this (first) board placement, as the sequencer's segments
  square_size_sigma: 0.0         # relative 1-sigma of the printed square size (e.g. 1.0e-4); 0 = exact.
                                 # > 0 estimates each board's scale with this prior
  # Other boards (core board_yaml.h), seen in part, corner by corner with ids:
  #   type: charuco, squares: [12, 9], square_size: 0.06, marker_size: 0.045,
  #     dictionary: DICT_5X5_1000, layout: opencv (or opencv_legacy: OpenCV before 4.6, white
  #     top-left square with an even number of rows), first_marker_id: 0
  #   type: aprilgrid, tags: [6, 6], tag_size: 0.088, tag_spacing: 0.3 (Kalibr's layout and ids)
  #   kalibr_target: aprilgrid.yaml  (a Kalibr target YAML as is, relative to this file; or its
  #     keys target_type, tagCols, tagRows, tagSize, tagSpacing right here)
# placements:                    # further board placements (several boards, or the board moved):
#   - name: board1               #   name used by the sequencer's plan segments / capture log
#     inner_corners: [9, 6]      #   defaults to the board above
#     square_size: 0.05          #   defaults to the board above (boards of other sizes seen in one
#                                #   image are told apart by their inner corner counts)
#     square_size_sigma: 1.0e-4  #   defaults to board.square_size_sigma

turntable:
  joint_states_topic: /turntable/joint_states  # sensor_msgs/JointState of the turntable driver
  outer_joint: turntable_outer   # joint about turntable_base Y
  inner_joint: turntable_inner   # joint about the platform X
  frame: turntable_platform      # parent frame of the camera transforms on /tf_static
  capture_log_topic: /sequencer/capture_log  # the sequencer's record of which placement an image shows

cameras:
  - name: cam0                   # camera name = its optical frame on tf
    image_topic: /cam0/image_raw # sensor_msgs/Image (or CompressedImage in bags)
    camera_info_topic: /cam0/camera_info  # default: <image topic namespace>/camera_info
    model: plumb_bob             # plumb_bob (fx, fy), plumb_bob_single_f (the paper's single f),
                                 # rational_polynomial (k1..k6, p1, p2: wide-angle), equidistant (fisheye),
                                 # or auto (each fitted, chosen by held-out reprojection error; no `fixed`)
    fixed: []                    # model parameters held at their initial value, e.g. [k3] or [p1, p2]
    focal_length_mm: 3.6         # data sheet: lens focal length (used when camera_info has no K)
    pixel_size_um: 3.0           # data sheet: pixel pitch
    default_fov_deg: 60.0        # horizontal field of view assumed when neither is known
    free_running: false          # true: its driver streams frames (no capture service); only the frame
                                 # the sequencer's capture log names (the first exposed after each
                                 # settle) is used, never one taken while the turntable moves
    # exposure_s: 0.01           # optional: exposure time of its images, s (default pairing.exposure_s);
                                 # pairing.mode moving takes the angles at stamp + exposure_s / 2
    # time_offset_s: 0.0         # optional: its clock minus the turntable's, s; held as given, or with
                                 # solver.estimate_time_offset the start of its estimate (images paired
                                 # during a sweep take the angles at stamp - time_offset_s)
    # rolling_shutter_line_delay_us: 0.0  # optional: rolling shutter, us per image row (row v exposed
                                 # v x this after row 0; 0 = global shutter); held, or with
                                 # solver.estimate_rolling_shutter the start of its estimate
  - name: cam1
    image_topic: /cam1/image_raw
    focal_length_mm: 3.6
    pixel_size_um: 3.0

pairing:                         # which turntable angles an image is given (turntable_calibration joint_state_buffer.h)
  mode: standstill               # standstill: an image is used when the turntable stood still at its exposure:
                                 # the one standstill definition (turntable_calibration_core/standstill.h), also
                                 # the driver's settle test (config/turntable.yaml settle.*); images exposed
                                 # while it moves are refused. moving: a sweep at constant speed: every image's
                                 # angles interpolated at its exposure's midpoint (stamp + exposure_s / 2) by a
                                 # local quadratic fit over the joint states around it, with their 1-sigma and the
                                 # angular velocities there (core exposure_interpolation.h); an image exposed
                                 # while the velocity changes, or at a gap in the joint states, is refused.
                                 # Images at a standstill get their standstill angles within their sigmas and
                                 # a velocity of ~0. The keys below are the standstill mode's unless marked
  window: 0.1                    # s: the angles must stand still from this long before the exposure to its end
                                 # (joint states after the end of the exposure are never used)
  exposure_s: 0.0                # s: exposure time of an image when its camera has no cameras[].exposure_s
  encoder_noise_arcsec: 1.0      # 1-sigma encoder noise of one joint state (the driver's settle.encoder_noise_arcsec;
                                 # moving too: the noise of the fit)
  noise_sigmas: 8.0              # angles (the main evidence): per axis the angle range over the window above
                                 # noise_sigmas x encoder noise + max_velocity x window length means "moving"
  max_velocity: 1.0e-3           # rad/s (~0.06°/s): the slowest motion that counts as moving; the reported
                                 # velocity (a second witness: servos dither at rest) refuses only when the
  min_samples: 3                 # window holds fewer than min_samples joint states
  max_gap: 0.1                   # s: with no joint state in the window, the nearest must be this close
                                 # (moving too: a larger gap between the joint states around the exposure
                                 # refuses the image, naming the gap)
  moving_window: 0.2             # moving: s: the joint states within +- half this of the exposure's midpoint are
                                 # fitted (and at least two on each side of the exposure; 0.2 s: the noise of the
                                 # standstill window's mean); where they show a change of acceleration outside
                                 # the exposure, only those before or after it are
  max_acceleration: 0.02         # moving: rad/s^2 (~1.1 deg/s^2): an exposure inside a velocity change with a
                                 # larger acceleration (by more than its noise) is refused as moving; up to it
                                 # the image is used (the fit models a constant acceleration)
  angle_accuracy_arcsec: 0.0     # 1-sigma of the encoders' reading at a standstill that averaging does not
                                 # remove (the turntable's accuracy: scale/interpolation error, repeatability).
                                 # Every image's angles carry a 1-sigma from their window (the mean's or, moving,
                                 # the fit's encoder noise, any motion left inside it) and this, in quadrature;
                                 # the sigmas of the result include what it does (images of one standstill
                                 # share one error)
                                 # (old key max_spread_arcsec: a fixed angle band instead of the noise band)

sweep:                           # continuous sweeps (issue 32): which frames of the free-running cameras are
                                 # detected (turntable_calibration frame_selection.h). A frame stamped inside a
                                 # row's span of the sequencer's sweep log (a "start" record to its "end") that
                                 # wants its camera is a candidate; detection cannot keep up with every camera
                                 # at full rate, so each camera's candidates are thinned evenly over the row to
                                 # r frames/s (r: the measured detection throughput shared among the cameras in
                                 # open rows). Every frame is counted: detected, skipped by the load, outside the
                                 # sweep, not chosen, not decodable (CalibrationStatus, observations.yaml).
                                 # Needs pairing.mode: moving (calibrate_bag refuses standstill for such a bag)
  log_topic: /sequencer/sweep_log  # turntable_calibration_msgs/SweepRecord of the sequencer
  max_frames_per_second: 0       # per camera, a fixed cap on the frames detected along a row (0 = none: the
                                 # live node adapts to the detection throughput; calibrate_bag detects every
                                 # frame of a row); given, both keep at most this many, spread evenly
  max_images: 20000              # the row frames kept for the solve, all free-running cameras together (each
                                 # its equal share; 0 = no limit). A detection costs ~10-25 KB until the solve
                                 # and the solve ~50 KB an image: past its share a camera's kept frames are
                                 # thinned evenly over the whole sweep (a grid of slots, its spacing doubled as
                                 # the sweep grows), so memory stays bounded however long the sweep; the frames
                                 # dropped count as skipped by the load (docs/results.md, "The live node under a
                                 # sweep's load"). Frames the capture log names are never dropped
  wait_s: 0.5                    # s (of the stamps): how long a frame in no known row waits for its record
                                 # (records and frames cross on the network) once a sweep log is seen
  wait_buffer_mb: 256            # MiB: the waiting frames of all cameras hold at most this many pixels (the
                                 # oldest are counted outside the sweep / not chosen and dropped)

clock:                           # each camera's clock against the turntable host's (several hosts)
  max_offset_s: 0.1              # s: a camera clock measured ahead by more is refused (images would be
                                 # paired with angles from the wrong moment; the settle dwell and the
                                 # sequencer's wait after a capture are about this long)
  warn_offset_s: 0.01            # s: a camera clock ahead by more is reported as a warning (with
                                 # solver.estimate_time_offset: as estimated in the solve, its value in
                                 # the result; beyond max_offset_s still refused)
  max_latency_s: 0.5             # s: images arriving later than max_offset_s + this after their stamps
                                 # are refused (a clock behind, or a driver that late)

solver:
  shared_board_pose: true        # one board pose shared by all cameras (false: per camera, as the paper)
  estimate_non_orthogonality: true  # turntable axis non-orthogonality (rotation about Z)
  estimate_axis_offset: true     # offset between the axes along Z
  estimate_outer_scale: false    # outer encoder scale error
  estimate_inner_scale: false    # inner encoder scale error
  estimate_time_offset: false    # each camera's clock offset (camera minus turntable, s) estimated through
                                 # its images' angular rates (pairing.mode moving, a sweep: rows swept
                                 # both ways); a camera seen at standstills only keeps cameras[].time_offset_s.
                                 # calibration.yaml: time_offset_s, time_offset_sigma_s
  estimate_rolling_shutter: false  # each camera's rolling-shutter line delay (us per row) estimated the
                                 # same way (calibration.yaml: rolling_shutter_line_delay_us, _sigma_us)
  init_with_calibrate_camera: true  # initial intrinsics by cv::calibrateCamera (else the data sheet)
  robust_loss: none              # none, huber or cauchy (against bad corners)
  robust_scale_px: 1.0           # scale of the robust loss (px)
  outlier_sigmas: 0.0            # with a robust loss: drop corners beyond this many sigmas and solve again (0 = keep)
  max_iterations: 200            # Levenberg-Marquardt iterations
  threads: 2                     # threads of the solve
  min_images_per_camera: 3       # a camera with fewer usable images is an error
  check_fit: true                # the goodness-of-fit check after the solve: a camera whose images the model
                                 # does not explain (a lens model too weak, a camera or board that moved, an
                                 # encoder scale error) is refused with its cause; single outlier images are
                                 # left out and named
  accept_misfit: false           # true: a camera that fails the check is written all the same, its verdict NOT
                                 # TRUSTED with the misfit named first (for looking at a misfit, never for use)
  projection_uncertainty_distance_m: 0.0  # range of the projection-uncertainty grid's points (0 = boards' mean distance)
  projection_uncertainty_limit_px: 0.1    # warn where the projection's 1-sigma exceeds this (px; 0 = never)

detection:
  max_search_dimension: 960      # search on a copy reduced to this longer side (px), refine at full size
  min_contrast: 20.0             # grey levels: darker or flatter images are refused as too dark
  min_sharpness: 4.0             # grey levels per px at the corners: below this the image is refused as blurred
  fallback_classic: true         # fall back to findChessboardCorners + cornerSubPix
  threads: 0                     # detection worker threads (0 = all cores)
  min_corners: 8                 # ChArUco / AprilGrid seen in part: fewest corners that make a view
  min_line_spread: 0.4           # ... and their RMS distance from one line, in corner pitches (two rows: 0.5)
