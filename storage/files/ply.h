// PLY meshes (Turk 1994; the format MeshLab, CloudCompare and Open3D read and write).
// Coordinates are metres, in the frame of whoever wrote the file (DESIGN "File formats elsewhere").
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "algo/core/result.h"
#include "algo/mesh/tri_mesh.h"

namespace fm {

// Limits on untrusted input. Counts are checked when the header is read, and the declared
// counts are checked against the bytes that follow end_header before anything is reserved,
// so memory stays within a small multiple of the input size.
inline constexpr std::uint64_t kPlyMaxVertices = 50'000'000;
inline constexpr std::uint64_t kPlyMaxFaces = 50'000'000;          // declared, and triangles after triangulation
inline constexpr std::uint64_t kPlyMaxOtherElements = 50'000'000;  // per element (edge, material, ...)
inline constexpr std::uintmax_t kPlyMaxFileBytes = std::uintmax_t{1} << 30;  // read_ply: 1 GiB
inline constexpr std::size_t kPlyMaxHeaderBytes = std::size_t{1} << 20;      // end_header within 1 MiB

// Parses a whole PLY file held in memory.
// Accepts: format ascii 1.0 and binary_little_endian 1.0 (decoded byte by byte, so the result
// is the same on any host endianness); comment and obj_info lines; elements in any order.
//  - element "vertex" (required): scalar properties x, y, z of type float/float32/double/float64,
//    in any order; every other property (scalar of any PLY type, or list) is skipped.
//  - element "face" (optional; absent = no faces): one list property named vertex_indices or
//    vertex_index, with any integer count and index type; other properties are skipped.
//    A polygon with n > 3 indices becomes the fan (v0,v1,v2), (v0,v2,v3), ..., (v0,v(n-2),v(n-1)),
//    which keeps its winding; exact for convex polygons. n < 3 is an error.
//  - any other element is skipped, with correct sizes in both formats.
// ASCII: one element instance per line; blank lines are ignored; a line with fewer or more
// values than its properties need is an error. After the last element only whitespace may
// follow (anything else means the header's counts are wrong). Binary: no byte may follow the
// last element, for the same reason.
// Errors (one line, "ply: <where>: <what>"): kParse for malformed input (not a PLY, missing
// end_header, truncated body, bad counts or tokens, NaN/inf coordinates, negative or
// out-of-range indices, missing x/y/z or face list); kUnsupported for valid PLY we do not read
// (binary_big_endian, version other than 1.0, integer coordinates, non-integer index lists);
// kOutOfRange for counts beyond the limits above or out of memory.
// Cost O(bytes). Allocates: the mesh (bounded as stated above). Thread-safe: yes (pure).
[[nodiscard]] Result<TriMesh> parse_ply(std::string_view bytes);

// Reads the whole file (at most kPlyMaxFileBytes, else kOutOfRange), then parse_ply().
// Errors: those of parse_ply, plus kIo (cannot open or read; message has strerror).
[[nodiscard]] Result<TriMesh> read_ply(const std::filesystem::path& path);

enum class PlyFormat : std::uint8_t { kAscii, kBinaryLittleEndian };

// Serialises `mesh` as "property double x/y/z" and "property list uchar int vertex_indices".
// Deterministic: the same mesh gives the same bytes on any host. ASCII writes every double with
// max_digits10 (17) significant digits, so parse_ply() returns the same bits in both formats.
// Does not validate: a NaN vertex or bad index is written as is (write_ply() checks first).
// Cost O(#V + #F). Allocates: the returned string (about 24 #V + 13 #F bytes in binary).
std::string ply_to_bytes(const TriMesh& mesh, PlyFormat format);

// Writes ply_to_bytes(mesh, format) atomically (see write_file_atomic in atomic_write.h):
// on any failure an existing file at `path` is untouched and no temp file is left.
// Errors: kInvalidArgument (non-finite coordinate, index out of range, or counts beyond the
// read limits, so we never write a file we would refuse to read), kIo (with strerror).
[[nodiscard]] Status write_ply(const std::filesystem::path& path, const TriMesh& mesh,
                               PlyFormat format = PlyFormat::kBinaryLittleEndian);

}  // namespace fm
