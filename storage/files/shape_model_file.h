// Face shape model files (algo/ssm ShapeModel), as `facemorph ssm-build` writes them.
//
// Layout, all little-endian, no padding:
//   magic "FMSSM\r\n\x1a" (8 bytes; catches text-mode and truncation damage like PNG's)
//   u32 version (1), u32 P (surface points), u32 K (modes), u32 training_count
//   P x i32   template vertex per surface point
//   3(P+4) x f64  mean (surface points, then left_eye, right_eye, nose_tip, chin), metres
//   K x f64   variances (m^2, decreasing)
//   3(P+4)K x f32  modes, column-major (mode 0 first)
//   u64       FNV-1a hash of every byte before it
// The reader checks the magic, the version, the limits (P <= kShapeModelMaxPoints,
// K <= kShapeModelMaxModes) and that the file size equals the size the header implies before
// anything is allocated, then the hash, then validate_shape_model().
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "algo/core/result.h"
#include "algo/ssm/shape_model.h"

namespace fm {

inline constexpr std::uint32_t kShapeModelFileVersion = 1;
inline constexpr std::uint32_t kShapeModelMaxPoints = 200'000;
inline constexpr std::uint32_t kShapeModelMaxModes = 500;
inline constexpr std::uintmax_t kShapeModelMaxFileBytes = std::uintmax_t{1} << 28;  // 256 MiB

// Errors (one line starting "shape model: "): kParse (not a model file, truncated, trailing
// bytes, hash mismatch, invalid content), kUnsupported (other version), kOutOfRange (sizes
// beyond the limits). Cost O(bytes). Thread-safe.
[[nodiscard]] Result<ssm::ShapeModel> parse_shape_model(std::string_view bytes);
[[nodiscard]] Result<ssm::ShapeModel> read_shape_model(const std::filesystem::path& path);

// Deterministic bytes (modes rounded to float32). Pre: validate_shape_model(m) passed.
std::string shape_model_to_bytes(const ssm::ShapeModel& m);
// Atomic write (atomic_write.h). Errors: kInvalidArgument (invalid model), kIo.
[[nodiscard]] Status write_shape_model(const std::filesystem::path& path, const ssm::ShapeModel& m);

}  // namespace fm
