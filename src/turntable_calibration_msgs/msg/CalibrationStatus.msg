# Status of the calibration node.
Header header
string state                 # "collecting", "solving", "solved", "failed"
string message
string[] cameras
int32[] images_received      # per camera
int32[] images_detected      # per camera: board found
int32[] images_rejected_moving   # per camera: taken while the turntable moved
int32[] images_no_board      # per camera
float64 rms_px               # last solve, 0 if none
