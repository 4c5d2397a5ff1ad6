# Progress of the capture sequencer.
Header header
int32 pose_index             # 1-based index of the current pose
int32 pose_count             # total poses in the plan
string camera                # camera triggered at this pose
float64 outer                # planned outer angle, rad
float64 inner                # planned inner angle, rad
string segment               # board placement / segment name
float64 elapsed              # seconds since the sweep started
float64 remaining            # estimated seconds left
string state                 # "moving", "capturing", "sweeping" (a row of a continuous plan), "paused", "done", "failed"
string message
