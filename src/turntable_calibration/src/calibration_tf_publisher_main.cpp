// rosrun turntable_calibration calibration_tf_publisher _calibration_file:=DIR/calibration.yaml
// (parameters: turntable_calibration/calibration_tf.h).
#include "turntable_calibration/calibration_tf.h"

int main(int argc, char** argv) { return turntable_calibration::calibrationTfPublisherMain(argc, argv); }
