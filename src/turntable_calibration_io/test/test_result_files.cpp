// The result-file library: round trips, refusal of a camera that cannot be used, atomic writes
// (a process killed half-way through a write leaves the previous file whole).
#include <turntable_calibration_io/atomic_file.h>
#include <turntable_calibration_io/calibration_file.h>
#include <turntable_calibration_io/exports.h>
#include <turntable_calibration_io/observations_file.h>
#include <turntable_calibration_io/verification_file.h>

#include <turntable_calibration_core/exceptions.h>
#include <turntable_calibration_core/pose.h>

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

using namespace turntable_calibration;

namespace {

std::string tempDir() {
  char tmpl[] = "/tmp/test_result_files_XXXXXX";
  const char* d = ::mkdtemp(tmpl);
  if (!d) throw std::runtime_error("mkdtemp failed");
  return d;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string l;
  while (std::getline(ss, l)) out.push_back(l);
  return out;
}

CalibrationFile twoCameras() {
  CalibrationFile f;
  for (int i = 0; i < 2; ++i) {
    CalibrationFileCamera c;
    c.name = "cam" + std::to_string(i);
    c.intrinsics.width = 1920;
    c.intrinsics.height = 1080;
    c.intrinsics.fx = 1400.125 + i;
    c.intrinsics.fy = 1399.5;
    c.intrinsics.cx = 959.25;
    c.intrinsics.cy = 541.0;
    c.intrinsics.dist = {-0.1, 0.05, 1e-4, -2e-4, 0.001};
    c.T_platform_camera = poseFromRpy(Eigen::Vector3d(0.1 * i, -0.05, 0.2), 0.1, 0.2 * i, -0.3);
    f.cameras.push_back(c);
  }
  return f;
}

}  // namespace

// calibration.yaml as written by main (turntable_calibration's results_io before this library,
// paper sweep, seed 11): every contract key reads back, and written again gives the very same
// lines for the contract keys (the extensions are not part of CalibrationFile; the full writer,
// calibrationResultYaml, is the same emitter as before, key for key).
TEST(CalibrationFile, ReadsTheFileOfMainAndWritesItsContractLinesByteForByte) {
  const std::string path = std::string(TEST_DATA_DIR) + "/calibration_main.yaml";
  const CalibrationFile f = readCalibrationFile(path);
  ASSERT_EQ(f.cameras.size(), 2u);
  EXPECT_EQ(f.platform_frame, "turntable_platform");
  EXPECT_EQ(f.cameras[0].name, "cam0");
  EXPECT_EQ(f.cameras[1].image_topic, "/cam1/image_raw");
  EXPECT_NE(f.turntable.non_orthogonality, 0.0);
  const std::vector<std::string> original = lines(readFileText(path));
  const std::vector<std::string> again = lines(calibrationFileYaml(f));
  int compared = 0;
  for (const std::string key : {"image_width:", "image_height:", "camera_matrix:", "distortion_model:",
                                "distortion_coefficients:", "T_platform_camera:", "turntable_frame:"}) {
    std::vector<std::string> a, b;
    for (const auto& l : original)
      if (l.find(key) != std::string::npos && l.find(key) == l.find_first_not_of(' ')) a.push_back(l);
    for (const auto& l : again)
      if (l.find(key) != std::string::npos && l.find(key) == l.find_first_not_of(' ')) b.push_back(l);
    EXPECT_EQ(a, b) << key;
    compared += static_cast<int>(a.size());
  }
  EXPECT_EQ(compared, 2 * 6 + 1);
  // And a second round trip is the identity on the whole text.
  EXPECT_EQ(calibrationFileYaml(parseCalibrationYaml(calibrationFileYaml(f))), calibrationFileYaml(f));
}

TEST(CalibrationFile, RoundTripKeepsEveryNumber) {
  CalibrationFile f = twoCameras();
  f.method = "control_field";
  f.cameras[1].num_views = 6;
  f.cameras[1].rotation_spread_rad = Eigen::Vector3d(1e-5, 2e-5, 3e-5);
  const CalibrationFile b = parseCalibrationYaml(calibrationFileYaml(f, "# test\n", 17));
  ASSERT_EQ(b.cameras.size(), 2u);
  EXPECT_EQ(b.method, "control_field");
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(b.cameras[i].intrinsics.fx, f.cameras[i].intrinsics.fx);
    EXPECT_EQ(b.cameras[i].intrinsics.dist, f.cameras[i].intrinsics.dist);
    EXPECT_LT((b.cameras[i].T_platform_camera.matrix() - f.cameras[i].T_platform_camera.matrix()).norm(), 1e-15);
  }
  EXPECT_EQ(b.cameras[1].num_views, 6);
  EXPECT_EQ(b.cameras[1].rotation_spread_rad, f.cameras[1].rotation_spread_rad);
}

TEST(CalibrationFile, EveryLensModelRoundTrips) {
  CalibrationFile f = twoCameras();
  f.cameras[0].intrinsics.setDistortion(DistortionModel::kRationalPolynomial,
                                        {0.82, -0.31, 2e-4, -1e-4, 0.02, 1.18, 0.05, 0.01});
  f.cameras[1].intrinsics.setDistortion(DistortionModel::kEquidistant, {-0.013, 0.0042, -0.0011, 0.0002});
  const std::string text = calibrationFileYaml(f);
  EXPECT_NE(text.find("distortion_model: rational_polynomial"), std::string::npos);
  EXPECT_NE(text.find("distortion_model: equidistant"), std::string::npos);
  const CalibrationFile b = parseCalibrationYaml(text);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(b.cameras[i].intrinsics.distortion_model, f.cameras[i].intrinsics.distortion_model);
    EXPECT_EQ(b.cameras[i].intrinsics.dist, f.cameras[i].intrinsics.dist);
    EXPECT_EQ(distortionModelOf(b.cameras[i].model), f.cameras[i].intrinsics.distortion_model);
  }
}

TEST(CalibrationFile, RefusesABadCameraNamingItAndTheKey) {
  const std::string good = calibrationFileYaml(twoCameras());
  auto expectRefused = [&](const std::string& text, const std::string& want) {
    try {
      parseCalibrationYaml(text, "DIR/calibration.yaml");
      ADD_FAILURE() << "accepted a bad camera, expected: " << want;
    } catch (const FileFormatError& e) {
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
    }
  };
  // cam1's T_platform_camera cut to 12 numbers: refused, not dropped.
  std::string bad = good;
  const auto at = bad.rfind("T_platform_camera: [");
  const auto end = bad.find(']', at);
  std::string m = bad.substr(at, end - at);
  for (int i = 0; i < 4; ++i) m = m.substr(0, m.rfind(','));
  bad.replace(at, end - at, m);
  expectRefused(bad, "DIR/calibration.yaml: cameras.cam1.T_platform_camera: expected 16 values, got 12");
  expectRefused(std::string(good).replace(good.find("image_width: 1920"), 17, "image_width: wide"),
                "DIR/calibration.yaml: cameras.cam0.image_width: expected a number, got 'wide'");
  expectRefused(std::string(good).replace(good.rfind("distortion_model: plumb_bob"), 27, "distortion_model: fisheye"),
                "cameras.cam1.distortion_model: supported: plumb_bob, rational_polynomial, equidistant; got 'fisheye'");
  // A known model with a coefficient count that does not fit it names both.
  expectRefused(std::string(good).replace(good.rfind("distortion_model: plumb_bob"), 27, "distortion_model: equidistant"),
                "cameras.cam1.distortion_coefficients: expected 4 values, got 5");
  expectRefused("turntable_frame: x\n", "DIR/calibration.yaml: cameras: required key is missing");
  expectRefused("[1, 2", "DIR/calibration.yaml: not valid YAML");
  EXPECT_THROW(readCalibrationFile("/nonexistent/calibration.yaml"), FileFormatError);
  // The writer refuses what the reader would refuse.
  CalibrationFile f = twoCameras();
  f.cameras[1].T_platform_camera.linear() *= 2.0;
  EXPECT_THROW(calibrationFileYaml(f), InvalidInput);
  f = twoCameras();
  f.cameras[0].intrinsics.fx = std::nan("");
  EXPECT_THROW(calibrationFileYaml(f), InvalidInput);
  EXPECT_THROW(calibrationFileYaml(CalibrationFile()), InvalidInput);
}

TEST(ObservationsFile, RoundTripAndErrorsNameTheKey) {
  PreparedData d;
  CameraSetup s;
  s.name = "cam0";
  s.initial = twoCameras().cameras[0].intrinsics;
  s.fixed = {"k3"};
  d.cameras.push_back(s);
  d.stats.emplace_back();
  d.intrinsics_source.push_back("data sheet");
  d.placements.emplace_back();
  d.placements[0].board.cols = 9;
  d.placements[0].board.rows = 6;
  d.placements[0].board.square_size = 0.05;
  Observation o;
  o.image_id = "cam0@12.5";
  o.stamp = 1700000000.123456;
  o.outer = 0.05;
  o.inner = -0.02;
  o.corner_ids = {0, 1};
  o.corners = {Eigen::Vector2d(10.25, 20.5), Eigen::Vector2d(30.125, 40.0)};
  d.observations.push_back(o);
  // An image paired at speed: its angles' sigmas, group and angular velocities.
  o.image_id = "cam0@12.7";
  o.outer_sigma = 2.5e-6;
  o.inner_sigma = 2.0e-6;
  o.angle_group = 3;
  o.outer_rate = 0.0349065850;
  o.inner_rate = -0.0087266463;
  o.angle_sample_stamps = {1766566800.123456789, 1766566800.133456789, 1766566800.143456789};
  o.angle_sample_weights = {0.25, 0.5000000000000001, 0.25};
  o.angle_sample_sigma = 4.8e-6;
  d.observations.push_back(o);
  d.rejections.push_back({"cam0", 13.0, "no board"});
  const std::string text = observationsYaml(d, "turntable_platform");
  const PreparedData b = parseObservationsYaml(text);
  ASSERT_EQ(b.observations.size(), 2u);
  EXPECT_EQ(b.observations[0].outer_rate, 0.0);  // a standstill image: no angle_rates key, 0
  EXPECT_EQ(b.observations[0].inner_rate, 0.0);
  EXPECT_EQ(text.find("angle_rates"), text.rfind("angle_rates"));  // written for the second only
  EXPECT_DOUBLE_EQ(b.observations[1].outer_rate, o.outer_rate);
  EXPECT_DOUBLE_EQ(b.observations[1].inner_rate, o.inner_rate);
  EXPECT_DOUBLE_EQ(b.observations[1].outer_sigma, o.outer_sigma);
  EXPECT_EQ(b.observations[1].angle_group, 3);
  EXPECT_EQ(b.observations[1].angle_sample_stamps, o.angle_sample_stamps);  // exactly: a sample is its stamp
  EXPECT_EQ(b.observations[1].angle_sample_weights, o.angle_sample_weights);
  EXPECT_DOUBLE_EQ(b.observations[1].angle_sample_sigma, o.angle_sample_sigma);
  EXPECT_TRUE(b.observations[0].angle_sample_stamps.empty());
  EXPECT_EQ(b.observations[0].stamp, o.stamp);
  EXPECT_EQ(b.observations[0].corners[1], o.corners[1]);
  EXPECT_EQ(b.cameras[0].fixed, s.fixed);
  EXPECT_EQ(b.intrinsics_source[0], "data sheet");
  EXPECT_EQ(b.stats[0].used, 2);
  // Placements and observations are written back byte for byte (stats and rejections are not read).
  const std::string again = observationsYaml(b, "turntable_platform");
  auto part = [](const std::string& t) { return t.substr(t.find("placements:"), t.find("rejected:") - t.find("placements:")); };
  EXPECT_EQ(part(again), part(text));
  try {
    parseObservationsYaml(std::string(text).replace(text.find("camera: cam0"), 12, "camera: cam9"), "obs.yaml");
    ADD_FAILURE();
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("obs.yaml: observations[0].camera: unknown camera cam9"), std::string::npos)
        << e.what();
  }
  d.observations[0].corners.pop_back();
  EXPECT_THROW(observationsYaml(d, "turntable_platform"), InvalidInput);
}

TEST(VerificationFile, RoundTripOfTheContractKeysAndErrorsNameTheKey) {
  VerificationResult R;
  R.false_alarm_rate = 0.01;
  R.sigma_used_px = 0.05;
  R.T_base_board = {Eigen::Isometry3d::Identity()};
  CameraVerification a;
  a.name = "cam0";
  a.verified = true;
  a.changed = false;
  a.statistic = 3.5;
  a.threshold = 16.8119;
  a.pose_change << 1e-5, -2e-5, 0.0, 1e-5, 0.0, -2e-5;
  a.pose_change_covariance = Eigen::Matrix<double, 6, 6>::Identity() * 1e-10;
  a.rotation_change = 2.2360679775e-5;
  a.rotation_change_sigma = 1e-5;
  a.translation_change = 2.2360679775e-5;
  a.translation_change_sigma = 1e-5;
  a.mdc_rotation = 6e-5;
  a.mdc_translation = 6e-5;
  a.intrinsics_estimated = true;
  a.intrinsics_change = {{"fx", "px", 0.5, 0.25}};
  CameraVerification b = a;
  b.name = "cam1";
  b.changed = true;
  b.statistic = 40.0;
  CameraVerification c;
  c.name = "cam2";
  c.note = "no verification image of this camera: no verdict";
  R.cameras = {a, b, c};
  const std::string text = verificationYaml(R, "/data/calibration.yaml", {"board0"}, 0.95, "2026-01-01T00:00:00Z");
  const VerificationFile v = parseVerificationYaml(text, "verification.yaml");
  ASSERT_EQ(v.cameras.size(), 3u);
  EXPECT_EQ(v.calibration, "/data/calibration.yaml");
  EXPECT_EQ(v.camera("cam0")->verdict, "unchanged");
  EXPECT_EQ(v.camera("cam1")->verdict, "changed");
  EXPECT_EQ(v.camera("cam2")->verdict, "no_verdict");
  EXPECT_TRUE(v.anyChanged());
  EXPECT_NEAR(v.camera("cam0")->rotation_change_arcsec, 2.2360679775e-5 * 206264.806, 1e-4);
  EXPECT_NEAR(v.camera("cam0")->translation_change_sigma_mm, 0.01, 1e-9);
  EXPECT_NEAR(v.camera("cam1")->statistic, 40.0, 1e-9);
  EXPECT_NEAR(v.camera("cam0")->threshold, 16.8119, 1e-9);
  ASSERT_EQ(v.camera("cam0")->intrinsics_change.size(), 1u);
  EXPECT_NEAR(v.camera("cam0")->intrinsics_change[0].sigma, 0.25, 1e-12);
  EXPECT_NE(text.find("rotation_change_sigma_arcsec:"), std::string::npos);
  try {
    parseVerificationYaml(std::string(text).replace(text.find("verdict: changed"), 16, "verdict: moved"), "v.yaml");
    ADD_FAILURE();
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("v.yaml: cameras.cam1.verdict"), std::string::npos) << e.what();
  }
}

TEST(CalibrationFile, ReadsTheBoardsAndSigma0Extensions) {
  const std::string text = calibrationFileYaml(twoCameras()) +
                           "boards:\n  - {name: board0, inner_corners: [9, 6], square_size: 0.05}\nsigma0_px: 0.061\n";
  const CalibrationFile f = parseCalibrationYaml(text);
  ASSERT_EQ(f.boards.size(), 1u);
  EXPECT_EQ(f.boards[0].cols, 9);
  EXPECT_EQ(f.boards[0].rows, 6);
  EXPECT_DOUBLE_EQ(f.boards[0].square_size, 0.05);
  EXPECT_DOUBLE_EQ(f.sigma0_px, 0.061);
  const StoredCalibration s = toStoredCalibration(f);
  ASSERT_EQ(s.cameras.size(), 2u);
  EXPECT_DOUBLE_EQ(s.sigma0_px, 0.061);
  EXPECT_TRUE(s.cameras[1].T_platform_camera.isApprox(f.cameras[1].T_platform_camera));
  // A calibration whose covariance counted the paired angles: the verification takes the corners'
  // share of the noise (covariance_sigma_px), as that covariance did.
  const CalibrationFile g = parseCalibrationYaml(text + "covariance_sigma_px: 0.052\n");
  EXPECT_DOUBLE_EQ(g.sigma0_px, 0.061);
  EXPECT_DOUBLE_EQ(g.covariance_sigma_px, 0.052);
  EXPECT_DOUBLE_EQ(toStoredCalibration(g).sigma0_px, 0.052);
  EXPECT_DOUBLE_EQ(f.covariance_sigma_px, 0.0);
}

TEST(CalibrationFile, ReadsTheModelCovarianceAndAnOlderFileWithoutIt) {
  const CalibrationFile old = readCalibrationFile(std::string(TEST_DATA_DIR) + "/calibration_main.yaml");
  EXPECT_TRUE(old.covariance_parameters.empty());
  EXPECT_FALSE(toStoredCalibration(old).hasCovariance());
  const std::string text = calibrationFileYaml(twoCameras()) +
                           "model_covariance:\n  parameters: [cam0.fx, cam1.T_platform_camera.rx]\n"
                           "  matrix: [4.0, 1.0e-6, 1.0e-6, 2.5e-9]\n";
  const StoredCalibration s = toStoredCalibration(parseCalibrationYaml(text));
  ASSERT_TRUE(s.hasCovariance());
  ASSERT_EQ(s.covariance_parameters, (std::vector<std::string>{"cam0.fx", "cam1.T_platform_camera.rx"}));
  ASSERT_EQ(s.covariance.rows(), 2);
  EXPECT_DOUBLE_EQ(s.covariance(0, 0), 4.0);
  EXPECT_DOUBLE_EQ(s.covariance(1, 0), 1e-6);
  EXPECT_DOUBLE_EQ(s.covariance(1, 1), 2.5e-9);
  try {
    parseCalibrationYaml(text.substr(0, text.rfind(", 2.5e-9")) + "]\n", "c.yaml");
    ADD_FAILURE() << "3 numbers for a 2x2 covariance were accepted";
  } catch (const FileFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("model_covariance.matrix"), std::string::npos) << e.what();
  }
}

// The cameras' time (issue 32): a clock offset estimated with its 1-sigma, a line delay given;
// written where modelled, read back; a camera without a time model has none of the keys and
// reads as 0, not estimated.
TEST(CalibrationFile, WritesAndReadsTheCamerasTime) {
  CalibrationResult R;
  const CalibrationFile contract = twoCameras();
  for (const auto& c : contract.cameras) {
    CameraResult cr;
    cr.name = c.name;
    cr.intrinsics = c.intrinsics;
    cr.T_platform_camera = c.T_platform_camera;
    R.cameras.push_back(cr);
  }
  ParameterEstimate d;
  d.name = "cam1.time_offset";
  d.unit = "s";
  d.value = 0.0201;
  d.sigma = 2.5e-5;
  ParameterEstimate l;
  l.name = "cam1.rolling_shutter_line_delay";
  l.unit = "us";
  l.value = 15.0;
  l.fixed = true;
  R.cameras[1].time_offset = d;
  R.cameras[1].line_delay = l;
  const std::string text = calibrationResultYaml(R, ResultFileContext());
  EXPECT_EQ(text.find("time_offset_s:"), text.rfind("time_offset_s:"));  // cam1 only
  const CalibrationFile f = parseCalibrationYaml(text);
  ASSERT_EQ(f.cameras.size(), 2u);
  EXPECT_DOUBLE_EQ(f.cameras[1].time_offset_s, 0.0201);
  EXPECT_DOUBLE_EQ(f.cameras[1].time_offset_sigma_s, 2.5e-5);
  EXPECT_TRUE(f.cameras[1].time_offset_estimated);
  EXPECT_DOUBLE_EQ(f.cameras[1].rolling_shutter_line_delay_us, 15.0);
  EXPECT_TRUE(std::isnan(f.cameras[1].rolling_shutter_line_delay_sigma_us));
  EXPECT_FALSE(f.cameras[1].rolling_shutter_line_delay_estimated);
  EXPECT_DOUBLE_EQ(f.cameras[0].time_offset_s, 0.0);
  EXPECT_FALSE(f.cameras[0].time_offset_estimated);
  EXPECT_TRUE(std::isnan(f.cameras[0].time_offset_sigma_s));
  // The Python reader (turntable_calibration_files) reads the same keys.
  const std::string dir = tempDir();
  {
    std::ofstream(dir + "/calibration.yaml") << text;
  }
  const std::string cmd =
      "/usr/bin/python3 -c \"import sys; from turntable_calibration_files.results import load_calibration; "
      "c = load_calibration(sys.argv[1]); a, b = c.camera('cam0'), c.camera('cam1'); "
      "ok = (b.time_offset_s == 0.0201 and b.time_offset_sigma_s == 2.5e-5 and b.time_offset_estimated and "
      "b.rolling_shutter_line_delay_us == 15.0 and b.rolling_shutter_line_delay_sigma_us is None and "
      "not b.rolling_shutter_line_delay_estimated and a.time_offset_s == 0.0 and not a.time_offset_estimated); "
      "sys.exit(0 if ok else 1)\" " + dir + "/calibration.yaml";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

TEST(AtomicFile, KeepsThePreviousAndNeverLeavesAPartialFile) {
  const std::string dir = tempDir();
  const std::string p = dir + "/calibration.yaml";
  EXPECT_EQ(writeFileAtomically(p, "first\n", true), "");
  const std::string kept = writeFileAtomically(p, "second\n", true);
  ASSERT_FALSE(kept.empty());
  EXPECT_EQ(readFileText(kept), "first\n");
  EXPECT_EQ(readFileText(p), "second\n");
  EXPECT_THROW(writeFileAtomically(dir + "/no/such/folder/x.yaml", "x", false), FileFormatError);
  EXPECT_EQ(readFileText(p), "second\n");
}

// A process killed half-way through writing (the LD_PRELOAD shim of test/fault_injection, the one
// the node's crash test uses): calibration.yaml is still the previous, complete file.
TEST(AtomicFile, ACrashWhileWritingLeavesThePreviousFile) {
  const std::string dir = tempDir();
  const std::string so = dir + "/crash_on_write.so";
  const std::string cc = "cc -shared -fPIC -o " + so + " " CRASH_SHIM_SOURCE " -ldl";
  ASSERT_EQ(std::system(cc.c_str()), 0) << cc;
  const std::string p = dir + "/calibration.yaml";
  writeFileAtomically(p, "previous: complete\n", false);
  for (const char* mode : {"write", "rename"}) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::setenv("LD_PRELOAD", so.c_str(), 1);
      ::setenv("TC_CRASH_FILE", "calibration.yaml", 1);
      ::setenv("TC_CRASH_AT", mode, 1);
      ::setenv("TC_IO_CRASH_CHILD", p.c_str(), 1);
      char self[4096];
      const ssize_t n = ::readlink("/proc/self/exe", self, sizeof(self) - 1);
      if (n <= 0) ::_exit(99);
      self[n] = 0;
      ::execl(self, self, static_cast<char*>(nullptr));
      ::_exit(98);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status)) << mode;
    EXPECT_EQ(WEXITSTATUS(status), 86) << mode << ": the shim did not kill the writer";
    EXPECT_EQ(readFileText(p), "previous: complete\n") << mode;
  }
  // Each killed writer left its temporary; the next write of any file of the folder removes them
  // (so the second child already removed the first one's), but not that of a writer still alive.
  auto temporaries = [&dir] {
    std::vector<std::string> out;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (e.path().filename().string().find(".tmp-") != std::string::npos) out.push_back(e.path().string());
    return out;
  };
  ASSERT_EQ(temporaries().size(), 1u) << "expected the temporary of the last crashed writer only";
  const pid_t alive = ::fork();
  ASSERT_GE(alive, 0);
  if (alive == 0) {
    ::pause();
    ::_exit(0);
  }
  const std::string busy = dir + "/camchain.yaml.tmp-" + std::to_string(alive);
  std::ofstream(busy) << "being written\n";
  std::ofstream(dir + "/notes.tmp-abc") << "not a temporary of ours\n";
  writeFileAtomically(dir + "/camchain.yaml", "next\n", true);
  const auto left = temporaries();
  ::kill(alive, SIGKILL);
  ::waitpid(alive, nullptr, 0);
  std::vector<std::string> expected{busy, dir + "/notes.tmp-abc"};
  std::vector<std::string> got = left;
  std::sort(got.begin(), got.end());
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(got, expected);
  EXPECT_EQ(readFileText(p), "previous: complete\n");
}

int main(int argc, char** argv) {
  if (const char* target = std::getenv("TC_IO_CRASH_CHILD")) {
    // The child of the crash test: write a long new file over `target` (the shim kills it).
    writeFileAtomically(target, std::string(100000, 'x') + "\n", true);
    return 0;
  }
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
