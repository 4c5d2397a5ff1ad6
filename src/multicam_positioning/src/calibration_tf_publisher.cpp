// Publishes a calibration.yaml (the turntable calibration's or the control-field calibration's)
// on /tf_static: <~parent_frame> → camN = T_platform_camera. For a control-field file (whose
// platform frame is cam0) this makes ~parent_frame coincide with cam0; only the camera-to-camera
// transforms matter to the positioning node.
//   rosrun multicam_positioning calibration_tf_publisher _calibration_file:=DIR/calibration.yaml
// The one implementation is turntable_calibration's (calibration_tf.h, its parameters); this name
// is kept for the callers of the positioning package.
#include <turntable_calibration/calibration_tf.h>

int main(int argc, char** argv) { return turntable_calibration::calibrationTfPublisherMain(argc, argv); }
