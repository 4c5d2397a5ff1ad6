# One row of a continuous sweep (issue 32): /sequencer/sweep_log, live and in the run's bag.
# The sequencer publishes it twice per row: state "start" just before it commands the row's
# constant-speed move (frames of `cameras` stamped from `start` on are wanted: the calibration
# node detects them, under its skip rule), then "end" once the move has ended (`end` set: frames
# stamped after it are not wanted); "aborted" when the row's move failed (the frames of
# [start, end] are still usable: the pairing judges each one).
# Times are the turntable host's (ROS time); frame stamps are compared with them as they are.
Header header            # stamp = when published
string state             # "start" | "end" | "aborted"
string segment           # board placement / plan segment
string[] cameras         # cameras whose frames are wanted along this row
int32 row_index          # 1-based position of the row in the plan
int32 row_count          # rows in the plan
string key               # the row's key in the plan (sweep_planner.planning.SweepRow.key)
string plan_digest       # digest of the plan this run follows
string axis              # "outer" or "inner": the axis swept along the row
float64 from_outer       # planned start of the useful (constant-speed) span, rad
float64 from_inner
float64 to_outer         # planned end of the useful span, rad
float64 to_inner
float64 speed            # planned angular speed along the row, rad/s
time start               # frames stamped from this time on are wanted
time end                 # ... up to this time ("start" records: zero, open)
float64 elapsed          # seconds since the sweep started
float64 remaining        # estimated seconds left, -1 = not yet known
