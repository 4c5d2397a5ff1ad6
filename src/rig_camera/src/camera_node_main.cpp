// rosrun rig_camera camera_node _camera_name:=cam0 _backend:=sim _sim_world:=/path/sim_world.yaml
//
// The node is named <camera_name>_camera (e.g. /cam0_camera, so that several cameras can run side
// by side) unless __name:= is given; its topics and services live in <ns>/<camera_name>/.
#include "rig_camera/camera_node.h"

#include <cstring>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  std::string node_name = "camera_node";
  bool has_name = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("__name:=", 0) == 0) has_name = true;
    if (a.rfind("_camera_name:=", 0) == 0 && a.size() > std::strlen("_camera_name:="))
      node_name = a.substr(std::strlen("_camera_name:=")) + "_camera";
  }
  if (has_name) node_name = "camera_node";  // __name:= overrides it in ros::init
  ros::init(argc, argv, node_name);
  ros::NodeHandle nh, pnh("~");
  try {
    rig_camera::CameraNode node(nh, pnh);
    ros::AsyncSpinner spinner(2);  // joint states keep arriving while a frame renders
    spinner.start();
    ros::waitForShutdown();
  } catch (const std::exception& e) {
    ROS_FATAL("%s: %s", ros::this_node::getName().c_str(), e.what());
    return 1;
  }
  return 0;
}
