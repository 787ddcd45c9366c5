// A millimetre recording (as an OpenNI2 sensor gives its frames: `facemorph simulate
// --depth-format mm`) scans to the same four measurements as its disparity twin (the same
// simulated Kinect frames as libfreenect gives them), within the difference the rounding to
// millimetres makes. The whole chain of `facemorph scan`: ReplaySource -> ScanSession (pose
// head finder) -> shape model fit -> measurements.
//
// The tolerance, from the two quantisations. The simulated Kinect quantises depth in disparity
// steps of z^2 * |kKinectRawScale| = 1.97 mm at the protocol's 0.8 m (kinect_depth_step). The
// millimetre twin is those same depths rounded to 1 mm: every sample moves by at most
// eps = 0.5 mm along its ray, a quarter of the disparity step, and nothing else differs (same
// frames, same pixels with data). A weighted average of samples each moved by at most eps moves
// by at most eps, so the fused surface moves by at most eps, and so does every point the
// measurements use (eye centres, nose tip, chin, the surface the curves lie on), as far as the
// shape model's fit follows the surface it is fitted to. Then, D = D_eye:
//   D_eye: two centres, |dD| <= 2 eps.
//   A section at radius r = k D about the nose tip (Morpho_E k = 1.5, Morpho_G k = 1.65): the
//   centre moves by eps, the radius by 2 k eps, the surface by eps, so the curve's own radius by
//   at most (2 + 2k) eps and its length relatively by (2 + 2k) eps / (k D); divided by D
//   (relative 2 eps / D) the normalised length moves by at most ((2 + 2k) / k + 2) eps / D.
//   Annuli (the area between k = 1.4 and 1.55): twice the relative bound of its inner radius,
//   plus twice D's: (2 (2 + 2k) / k + 4) eps / D with k = 1.4.
//   AB: each end (where the spheres about the nose tip and the chin, radii lambda D, meet on the
//   surface) moves by at most (2 + 2 lambda_max) eps, so the path by twice that:
//   relative 2 (2 + 2 lambda_max) eps / AB + 2 eps / D.
// With D about 60 mm these are 4.4 % (E), 4.3 % (G), 8.9 % (Annuli), 5.3 % (AB at 150 mm):
// worst cases, every shift against the measurement. The test computes them from the scan's own
// D_eye and AB and prints the differences found (the report states them).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "scan/model_files.h"
#include "tools/pipeline_steps.h"

namespace fm::tools {
namespace depth_format_test {  // this file's own names (test executables are unity builds)
namespace {

namespace fs = std::filesystem;

struct Scan {
  FaceMeasurements m;
  int fused = 0;
  bool trusted = false;
};

Result<Scan> simulate_and_scan(const std::string& depth_format, const fs::path& dir) {
  fs::remove_all(dir);
  HeadChoice choice;
  choice.subject_seed = 6;
  choice.sex = "f";
  choice.fat = 0.4;
  auto head = load_head(choice);
  if (!head) return std::move(head).error();
  SimulationSpec spec;
  spec.acq.frames = 50;  // the protocol's whole turn, compressed into 50 frames
  spec.acq.seed = 21;
  spec.depth_format = depth_format;
  auto frames = write_simulated_recording(*head, spec, dir);
  if (!frames) return std::move(frames).error();
  static const auto shape = scan::load_shape_model(FM_SHAPE_MODEL_FILE);
  static const auto face = scan::load_face_model(FM_FACE_MODEL_FILE);
  if (!shape) return shape.error();
  if (!face) return face.error();
  auto run = reconstruct_recording(dir, &face->model, nullptr, &shape->model);
  if (!run) return std::move(run).error();
  const scan::ScanVerdict v = run->session->label_and_measure();
  Scan out;
  out.trusted = v.trusted;
  out.fused = run->session->frame_summary().fused;
  if (v.measurements) out.m = *v.measurements;
  fs::remove_all(dir);
  return out;
}

double rel(double a, double b) { return std::fabs(a - b) / std::fabs(b); }

TEST(DepthFormat, AMillimetreRecordingMeasuresAsItsDisparityTwin) {
  const fs::path base = fs::path(::testing::TempDir()) / ("fm_depthfmt_" + std::to_string(::getpid()));
  auto disparity = simulate_and_scan("raw11", base / "raw11");
  ASSERT_TRUE(disparity.ok()) << disparity.error().message;
  auto mm = simulate_and_scan("mm", base / "mm");
  ASSERT_TRUE(mm.ok()) << mm.error().message;
  fs::remove_all(base);
  ASSERT_TRUE(disparity->trusted);
  ASSERT_TRUE(mm->trusted);
  const FaceMeasurements& a = mm->m;
  const FaceMeasurements& b = disparity->m;
  std::printf("[ info     ] fused %d / %d frames; D_eye %.3f / %.3f mm (%+.3f mm)\n", mm->fused, disparity->fused,
              a.d_eye_m * 1e3, b.d_eye_m * 1e3, (a.d_eye_m - b.d_eye_m) * 1e3);
  std::printf("[ info     ] mm vs disparity: Morpho_E %.5f / %.5f (%.3f %%), Morpho_G %.5f / %.5f (%.3f %%), "
              "Annuli %.5f / %.5f (%.3f %%), AB %.5f / %.5f (%.3f %%)\n",
              a.morpho_e(), b.morpho_e(), 100 * rel(a.morpho_e(), b.morpho_e()), a.morpho_g(), b.morpho_g(),
              100 * rel(a.morpho_g(), b.morpho_g()), a.annuli(), b.annuli(), 100 * rel(a.annuli(), b.annuli()),
              a.ab_normalised(), b.ab_normalised(), 100 * rel(a.ab_normalised(), b.ab_normalised()));
  constexpr double kEps = 0.0005;  // rounding to 1 mm: at most half a millimetre per sample
  const double D = b.d_eye_m;
  const auto length_bound = [&](double k) { return ((2 + 2 * k) / k + 2) * kEps / D; };
  const double annuli_bound = (2 * (2 + 2 * 1.4) / 1.4 + 4) * kEps / D;
  const MeasurementParams params;  // what the scan measured with
  const double lambda_max = std::max(params.lambda_nose, params.lambda_chin);
  const double ab_bound = 2 * (2 + 2 * lambda_max) * kEps / b.ab.length_m + 2 * kEps / D;
  std::printf("[ info     ] bounds: D_eye %.1f mm, E %.2f %%, G %.2f %%, Annuli %.2f %%, AB %.2f %%\n", 2 * kEps * 1e3,
              100 * length_bound(1.5), 100 * length_bound(1.65), 100 * annuli_bound, 100 * ab_bound);
  EXPECT_NEAR(a.d_eye_m, b.d_eye_m, 2 * kEps);
  EXPECT_LT(rel(a.morpho_e(), b.morpho_e()), length_bound(1.5));
  EXPECT_LT(rel(a.morpho_g(), b.morpho_g()), length_bound(1.65));
  EXPECT_LT(rel(a.annuli(), b.annuli()), annuli_bound);
  EXPECT_LT(rel(a.ab_normalised(), b.ab_normalised()), ab_bound);
}

}  // namespace
}  // namespace depth_format_test
}  // namespace fm::tools
