#include "multicam_positioning/positioning_node.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "positioning_node");
  ros::NodeHandle nh, pnh("~");
  try {
    multicam_positioning::PositioningNode node(nh, pnh);
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL("positioning_node: %s", e.what());
    return 1;
  }
  return 0;
}
