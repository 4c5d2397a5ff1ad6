# A Kalibr target YAML as Kalibr's users have it (kalibr_calibrate_cameras --target FILE), read as is
# by the core's board reader (board_yaml.h): config/sim_world_aprilgrid.yaml renders it and a solver
# config takes it with `board: {kalibr_target: kalibr_aprilgrid_6x6.yaml}`. 6 x 6 tag36h11 tags of
# 60 mm, 18 mm apart: a 0.45 x 0.45 m print (tag 0 at the print's bottom left, as Kalibr numbers them).
target_type: 'aprilgrid' # grid type
tagCols: 6               # number of apriltags along x
tagRows: 6               # number of apriltags along y
tagSize: 0.06            # size of an apriltag, edge to edge of its black border (m)
tagSpacing: 0.3          # space between tags as a fraction of tagSize
