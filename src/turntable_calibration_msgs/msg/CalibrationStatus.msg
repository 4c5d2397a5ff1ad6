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
float64[] clock_offset_s     # per camera: its clock minus the turntable host's (s, from header stamps
                             # against arrival times; a lower bound), NaN until measured
string[] clock_warnings      # cameras whose clock offset is reported or refused, in words
int32[] frames_not_chosen    # per camera (free-running): frames no capture-log record named, not used
# Frame accounting (issue 32; turntable_calibration frame_selection.h), per camera:
# images_received = frames_detected + frames_skipped_load + frames_outside_sweep + frames_not_chosen
#                   + frames_undecodable + frames_pending
int32[] frames_detected      # given to detection (board found or not): every frame of a triggered camera,
                             # a free-running camera's frames the capture log names or the load rule kept
                             # (and the detection budget did not drop)
int32[] frames_skipped_load  # in a sweep row, skipped by the load rule (detection cannot keep up), or
                             # dropped or skipped to keep the detection budget (sweep.max_images)
int32[] frames_outside_sweep # in no sweep row of the sweep log (a sweep log seen), not used
int32[] frames_undecodable   # the message could not be decoded
int32[] frames_pending       # waiting for their record (frame_selection's short wait)
float64 detection_rate       # frames/s detection was measured to complete (the load rule's throughput)
float64[] frames_per_second  # per camera: the rate the load rule keeps now (inf: every frame)
