# A real rig for scripts/real_rig.py: which nodes to start and with what. Paths are relative to
# this file's folder unless absolute.
master_port: 0                   # roscore port; 0 = a free port (an existing master: set use_master)
use_master: ""                   # e.g. http://localhost:11311 to join a running master instead
turntable:
  config: turntable.yaml         # the driver's configuration (backend serial for a real controller)
  backend: serial                # serial (Newport ESP301), pi_gcs (PI GCS 2.0), trajectory (a ros_control
                                 # turntable: its driver runs already; see turntable.yaml's trajectory) or sim
  port: /dev/ttyUSB0             # serial port of the controller (serial, pi_gcs)
cameras:                         # one camera node per entry (rig_camera, opencv backend)
  - name: cam0                   # camera name = namespace and optical frame
    driver: rig_camera           # rig_camera: start its OpenCV camera node; external: the camera's own ROS
                                 # driver publishes /cam0/image_raw already (then device, width, ... unused)
    device: "0"                  # cv::VideoCapture device: index, file, URL or GStreamer pipeline
    width: 1920                  # requested resolution
    height: 1080
    exposure: -1                 # device exposure; < 0 leaves the device's setting
    rate: 0                      # > 0: free-running at this frame rate (Hz; the sequencer's --no-trigger);
                                 # a continuous plan (rows) needs it; 0: triggered per pose
  - name: cam1
    device: "1"
    width: 1920
    height: 1080
    exposure: -1
calibration: solver.yaml         # the solver configuration (board, cameras, solver)
rig: rig_nominal.yaml            # the nominal rig description the sequencer plans from
plan: coverage                   # the sequencer's plan options as on its command line (the same names):
                                 # paper, coverage, "planned --max-poses 32", "planned --target-rotation-arcsec 20
                                 # --target-translation-mm 0.25", "--plan-file my_plan.yaml" (plan_sweep --output;
                                 # relative to this folder); real_rig.py's own plan options replace it
preflight:                       # real_rig.py --preflight: its options (rosrun rig_preflight preflight --help)
  captures: 8                    # exposures per camera at its first pose (their spread: the corner noise)
  step_deg: 3.0                  # the short moves of each axis
  steps_per_axis: 3              # how many (and back): the ringing is fitted over all of them
  hold_s: 6.0                    # the standstill the encoder noise is measured over
  trace_s: 2.5                   # recorded after each move: its ringing
