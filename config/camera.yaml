# Example parameters of one rig_camera camera_node (src/rig_camera/README.md). Load them into the
# node's private namespace, which is /<camera_name>_camera unless __name:= is given:
#   rosparam load config/camera.yaml /cam0_camera
#   rosrun rig_camera camera_node _camera_name:=cam0 _sim_world:=$PWD/config/sim_world.yaml
# (parameters given on the command line override the loaded ones).
camera_name: cam0                # required: the node serves /cam0/image_raw, /cam0/capture, ...
backend: sim                     # sim (render the sim world) or opencv (cv::VideoCapture)
frame_id: cam0                   # header.frame_id of images and camera_info (the optical frame)
encoding: mono8                  # mono8 or bgr8
rate: 0.0                        # free-running frame rate (Hz); 0 = expose only on /cam0/capture
camera_info_url: ""              # where set_camera_info stores the calibration, e.g. file:///data/cam0.yaml;
                                 # "" = camera_info_manager's default, $ROS_HOME/camera_info/cam0.yaml

# sim backend
# sim_world: /path/to/config/sim_world.yaml   # required with backend sim (absolute path)
sim_camera: cam0                 # camera of the sim world to render (default: camera_name)
true_joint_states_topic: /sim/turntable/true_joint_states  # TRUE angles from the sim turntable driver

# opencv backend
device: "0"                      # required with backend opencv: index, file, image pattern
                                 # (/data/frame_%03d.png), URL, or GStreamer pipeline
api: any                         # any, v4l2, gstreamer, ffmpeg or images (cv::VideoCapture API)
width: 0                         # requested frame width (px); 0 = the device's default
height: 0                        # requested frame height (px); 0 = the device's default
fps: 0.0                         # requested device frame rate; 0 = the device's default
exposure: -1.0                   # CAP_PROP_EXPOSURE (device units); < 0 = leave the device's setting
reconnect_interval: 1.0          # s between attempts to reopen a device that disappeared
