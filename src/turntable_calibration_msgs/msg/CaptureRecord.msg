# One confirmed capture of the sequencer: /sequencer/capture_log, live and in the run's bag.
# (Bags recorded before this message carry the log as SequencerProgress, state "captured", with
# these details as JSON in `message`; capture_sequencer.bagio and the calibration read both.)
Header header            # stamp = the captured image's header stamp, exactly; frame_id = camera
string camera            # camera triggered at this pose
string segment           # board placement / plan segment
int32 pose_index         # 1-based position of the pose in the plan
int32 pose_count         # poses in the plan
string key               # the pose's key in the plan: "segment/camera/outer_deg/inner_deg"
string pose_id           # "segment/camera/NNNN"
string plan_digest       # digest of the plan this run follows
float64 outer            # PLANNED outer angle, rad
float64 inner            # PLANNED inner angle, rad
float64 measured_outer   # the driver's settled outer encoder angle, rad
float64 measured_inner   # the driver's settled inner encoder angle, rad
time settle_stamp        # when the driver reported the pose settled
uint32 image_seq         # header.seq of the captured image
bool triggered           # the camera was triggered (false: a free-running camera's next frame)
int32 attempts           # capture attempts it took
float64 elapsed          # seconds since the sweep started
float64 remaining        # estimated seconds left, -1 = not yet known
