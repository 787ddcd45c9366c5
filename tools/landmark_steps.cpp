#include "tools/landmark_steps.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <system_error>

#include "storage/files/shape_model_file.h"

namespace fm::tools {
namespace {

namespace fs = std::filesystem;

constexpr std::array<const char*, 4> kNames{"left_eye", "right_eye", "nose_tip", "chin"};

fs::path exe_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

nlohmann::ordered_json point(const Vec3& p) { return nlohmann::ordered_json::array({p.x(), p.y(), p.z()}); }

}  // namespace

Result<std::string> find_shape_model(const std::string& explicit_path) {
  if (!explicit_path.empty()) return explicit_path;
  if (const char* env = std::getenv(kShapeModelEnv); env != nullptr && *env != '\0') return std::string(env);
  const fs::path dir = exe_dir();
  std::error_code ec;
  std::string looked;
  for (const fs::path& c : {dir / kShapeModelFileName, dir / ".." / "share" / "facemorph" / kShapeModelFileName}) {
    if (!dir.empty() && fs::is_regular_file(c, ec)) return c.lexically_normal().string();
    looked += (looked.empty() ? "" : ", ") + c.lexically_normal().string();
  }
  return make_error(ErrorCode::kNotFound, std::string("no face shape model: give --model FILE or set ") + kShapeModelEnv +
                                              " (looked in " + looked + "; build one with facemorph ssm-build)");
}

Result<LoadedModel> load_shape_model(const std::string& explicit_path) {
  auto path = find_shape_model(explicit_path);
  if (!path) return std::move(path).error();
  auto m = read_shape_model(*path);
  if (!m) return std::move(m).error();
  return LoadedModel{std::move(*m), *path};
}

std::vector<std::string> fit_doubts(const ssm::ShapeFit& fit, const TrustLimits& limits) {
  std::vector<std::string> out;
  for (const ssm::FitDoubt& d : ssm::assess_fit(fit, limits)) out.push_back(d.text());
  return out;
}

nlohmann::ordered_json fit_to_json(const ssm::ShapeFit& fit) {
  nlohmann::ordered_json j;
  j["rms_mm"] = fit.rms_m * 1e3;
  j["inlier_share"] = fit.inlier_share;
  j["iterations"] = fit.iterations;
  j["scale"] = fit.T_target_model.scale;
  nlohmann::ordered_json conf, proj;
  for (std::size_t k = 0; k < 4; ++k) {
    conf[kNames[k]] = fit.confidence[k];
    proj[kNames[k]] = fit.projection_distance_m[k] * 1e3;
  }
  j["confidence"] = conf;
  j["projection_mm"] = proj;
  return j;
}

nlohmann::ordered_json landmarks_to_json_object(const FaceLandmarks& lm) {
  return {{"left_eye", point(lm.left_eye)}, {"right_eye", point(lm.right_eye)}, {"nose_tip", point(lm.nose_tip)},
          {"chin", point(lm.chin)}};
}

}  // namespace fm::tools
