// Generic face model files (algo/pose FaceModel), as `facemorph pose-model-build` writes them
// (data/pose/head_model.fmhm).
//
// Layout, all little-endian, no padding:
//   magic "FMHM\r\n\x1a\n" (8 bytes; catches text-mode and truncation damage like PNG's)
//   u32 version (2), u32 N (points), f32 spacing_m, u32 K (shape modes, <= kMaxShapeModes)
//   N x (3 f32 point, 3 f32 normal)   head frame, metres; normals unit
//   N x u8    region (1 = face, 2 = neck, 3 = scalp)
//   K x N x 3 f32   shape modes (FaceModel::modes, metres per standard deviation)
//   u64       FNV-1a hash of every byte before it
// Version 1 (no K, no modes: a rigid model) is still read.
// The reader checks the magic, the version, the limit (N <= kFaceModelMaxPoints) and that the
// file size equals the size the header implies before anything is allocated, then the hash,
// then the content (finite values, unit normals, known regions, at least 100 points).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "algo/core/result.h"
#include "algo/pose/face_model.h"

namespace fm {

inline constexpr std::uint32_t kFaceModelFileVersion = 2;
inline constexpr std::uint32_t kFaceModelMaxPoints = 1'000'000;

// Errors (one line starting "face model: "): kParse (not a model file, truncated, trailing
// bytes, hash mismatch, invalid content), kUnsupported (other version), kOutOfRange (too many
// points), kIo. Cost O(bytes). Thread-safe.
[[nodiscard]] Result<pose::FaceModel> parse_face_model(std::string_view bytes);
[[nodiscard]] Result<pose::FaceModel> read_face_model(const std::filesystem::path& path);
// Deterministic bytes. Pre: points, normals and region have the same size.
std::string face_model_to_bytes(const pose::FaceModel& m);
// Atomic write (atomic_write.h). Errors: kIo.
[[nodiscard]] Status write_face_model(const std::filesystem::path& path, const pose::FaceModel& m);

}  // namespace fm
