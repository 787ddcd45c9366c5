#include "scan/model_files.h"

#include <cstdlib>
#include <filesystem>
#include <system_error>

#include "storage/files/face_model_file.h"
#include "storage/files/shape_model_file.h"

namespace fm::scan {
namespace {

namespace fs = std::filesystem;

fs::path exe_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

}  // namespace

Result<std::string> find_model_file(const std::string& explicit_path, const char* env, const char* file_name,
                                    const std::string& what, const std::string& how_to_build) {
  if (!explicit_path.empty()) return explicit_path;
  if (const char* e = std::getenv(env); e != nullptr && *e != '\0') return std::string(e);
  const fs::path dir = exe_dir();
  std::error_code ec;
  std::string looked;
  for (const fs::path& c : {dir / file_name, dir / ".." / "share" / "facemorph" / file_name}) {
    if (!dir.empty() && fs::is_regular_file(c, ec)) return c.lexically_normal().string();
    looked += (looked.empty() ? "" : ", ") + c.lexically_normal().string();
  }
  return make_error(ErrorCode::kNotFound, "no " + what + ": give --model FILE or set " + env + " (looked in " + looked +
                                              "; " + how_to_build + ")");
}

Result<LoadedShapeModel> load_shape_model(const std::string& explicit_path) {
  auto path = find_model_file(explicit_path, kShapeModelEnv, kShapeModelFileName, "face shape model",
                              "build one with facemorph ssm-build");
  if (!path) return std::move(path).error();
  auto m = read_shape_model(*path);
  if (!m) return std::move(m).error();
  return LoadedShapeModel{std::move(*m), *path};
}

Result<LoadedFaceModel> load_face_model(const std::string& explicit_path) {
  auto path = find_model_file(explicit_path, kFaceModelEnv, kFaceModelFileName, "face model",
                              "build one with facemorph pose-model-build");
  if (!path) return std::move(path).error();
  auto m = read_face_model(*path);
  if (!m) return std::move(m).error();
  return LoadedFaceModel{std::move(*m), *path};
}

}  // namespace fm::scan
