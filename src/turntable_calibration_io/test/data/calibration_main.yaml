# Written by main (commit 57fd824) calibrate_bag: paper sweep (make_sim_bag --seed 11), fixed k3; the fixture of test_result_files.
# Turntable multi-camera calibration. T_platform_camera maps points from the camera's optical
# frame to the platform frame (row-major 4x4, metres). Sigmas are 1-sigma.
turntable_frame: turntable_platform
cameras:
  cam0:
    image_width: 1920
    image_height: 1080
    camera_matrix: [1252.3612187, 0, 963.662787972, 0, 1253.16335117, 538.847188066, 0, 0, 1]
    distortion_model: plumb_bob
    distortion_coefficients: [-0.407262766314, 0.220379260664, 0.000566011381184, -0.000460953140661, 0]
    T_platform_camera: [0.999981196576, -0.00354209547067, -0.0050060017658, 0.0321218018251, 0.003506944109, 0.999969257265, -0.00701326371218, -0.0178690644701, 0.00503068951724, 0.00699557607041, 0.99996287635, 0.0463005508786, 0, 0, 0, 1]
    model: plumb_bob
    image_topic: /cam0/image_raw
    rms_px: 0.059868776429
    num_images: 16
    num_corners: 864
    intrinsics:
      fx: {value: 1252.3612187, sigma: 1.05092830135, unit: px}
      fy: {value: 1253.16335117, sigma: 1.05419858628, unit: px}
      cx: {value: 963.662787972, sigma: 0.360135062272, unit: px}
      cy: {value: 538.847188066, sigma: 0.295209262712, unit: px}
      k1: {value: -0.407262766314, sigma: 0.000674771581218}
      k2: {value: 0.220379260664, sigma: 0.00276340537891}
      p1: {value: 0.000566011381184, sigma: 5.12713470438e-05}
      p2: {value: -0.000460953140661, sigma: 5.57239891919e-05}
      k3: {value: 0, fixed: true}
    T_platform_camera_parameters:
      rx: {value: 0.00700452107167, sigma: 0.000127057409983, unit: rad}
      ry: {value: -0.00501841813262, sigma: 0.000161294750425, unit: rad}
      rz: {value: 0.0035245707023, sigma: 1.66520509371e-05, unit: rad}
      tx: {value: 0.0321218018251, sigma: 0.000160251784804, unit: m}
      ty: {value: -0.0178690644701, sigma: 0.000134429259006, unit: m}
      tz: {value: 0.0463005508786, sigma: 0.000718896309765, unit: m}
  cam1:
    image_width: 1920
    image_height: 1080
    camera_matrix: [1256.79044765, 0, 957.597506503, 0, 1256.10471783, 541.776276494, 0, 0, 1]
    distortion_model: plumb_bob
    distortion_coefficients: [-0.404048795816, 0.223295329455, -0.000466590628763, 0.000710453600954, 0]
    T_platform_camera: [0.859784491477, -0.00354290319696, 0.51064476503, -0.0558508800007, 0.00658189561748, 0.999969751657, -0.00414420335103, -0.0188578858495, -0.51061463636, 0.00692413231178, 0.85978180344, 0.0255255194732, 0, 0, 0, 1]
    model: plumb_bob
    image_topic: /cam1/image_raw
    rms_px: 0.0488623594291
    num_images: 16
    num_corners: 864
    intrinsics:
      fx: {value: 1256.79044765, sigma: 1.18856478282, unit: px}
      fy: {value: 1256.10471783, sigma: 1.18802984182, unit: px}
      cx: {value: 957.597506503, sigma: 0.401401783756, unit: px}
      cy: {value: 541.776276494, sigma: 0.256558253324, unit: px}
      k1: {value: -0.404048795816, sigma: 0.000852039863328}
      k2: {value: 0.223295329455, sigma: 0.00471733521133}
      p1: {value: -0.000466590628763, sigma: 4.14987374189e-05}
      p2: {value: 0.000710453600954, sigma: 6.33883390806e-05}
      k3: {value: 0, fixed: true}
    T_platform_camera_parameters:
      rx: {value: 0.00580829765825, sigma: 0.000124395873461, unit: rad}
      ry: {value: 0.535923265274, sigma: 0.000199155318803, unit: rad}
      rz: {value: 0.00531316062647, sigma: 3.93656810989e-05, unit: rad}
      tx: {value: -0.0558508800007, sigma: 0.000468091798537, unit: m}
      ty: {value: -0.0188578858495, sigma: 0.000110146324464, unit: m}
      tz: {value: 0.0255255194732, sigma: 0.000739842859211, unit: m}
camera_to_camera:
  - from: cam0
    to: cam1
    T_from_to: [0.857222663227, -1.16538865894e-06, 0.514945924976, -0.0880790081122, -3.57890123362e-05, 0.999999997447, 6.18405536981e-05, -0.000822516655058, -0.514945923734, -7.14405301979e-05, 0.857222660997, -0.0203269338948, 0, 0, 0, 1]
    rotation_sigma_rad: [0.00016005851037, 0.000251754134882, 6.81306479835e-05]
    translation_sigma_m: [0.000489648213828, 0.000165010263162, 0.000954513840508]
turntable:
  non_orthogonality: {value: 8.45401953616e-05, sigma: 2.12088859825e-05, unit: rad}
  axis_offset: {value: 0.000202488921115, sigma: 2.21415211648e-05, unit: m}
  outer_scale: {value: 0, fixed: true}
  inner_scale: {value: 0, fixed: true}
boards:
  - name: board0
    inner_corners: [9, 6]
    square_size: 0.05
    num_images: 32
    T_base_board: [0.999617115493, -0.0091801439043, -0.0261026315119, -0.198791994218, 0.00872106701666, 0.999806241593, -0.0176471601654, -0.12669547606, 0.0262595773774, 0.0174127605425, 0.999503491923, 0.892570242431, 0, 0, 0, 1]
rms_px: 0.0546433919156
sigma0_px: 0.0388415422538
num_observations: 32
num_residuals: 3456
num_parameters: 36
rank: 36
num_outliers: 0
warnings:
  []
created: 2026-12-15T20:19:51Z
