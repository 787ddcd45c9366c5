// PLY meshes (storage/files/ply.h parse_ply): any bytes. A mesh it accepts has finite vertices
// and in-range indices, and survives a write and a re-read in both formats bit for bit.
#include <cmath>
#include <cstring>

#include "storage/files/ply.h"
#include "tests/fuzz/fuzz_target.h"

namespace fm::fuzz_ply {
namespace {

bool same(const TriMesh& a, const TriMesh& b) {
  if (a.vertices.size() != b.vertices.size() || a.faces.size() != b.faces.size()) return false;
  for (std::size_t i = 0; i < a.vertices.size(); ++i) {
    if (std::memcmp(a.vertices[i].data(), b.vertices[i].data(), 3 * sizeof(double)) != 0) return false;
  }
  for (std::size_t i = 0; i < a.faces.size(); ++i) {
    if (a.faces[i] != b.faces[i]) return false;
  }
  return true;
}

}  // namespace
}  // namespace fm::fuzz_ply

FM_FUZZ_TARGET(ply) {
  using namespace fm;
  const Result<TriMesh> mesh = parse_ply(fuzz::as_text(data, size));
  if (!mesh) {
    FM_FUZZ_CHECK(fuzz::one_line(mesh.error().message) && mesh.error().message.rfind("ply: ", 0) == 0);
    return 0;
  }
  const auto n = static_cast<std::int64_t>(mesh->vertices.size());
  for (const Vec3& v : mesh->vertices) FM_FUZZ_CHECK(v.allFinite());
  for (const Face& f : mesh->faces) {
    for (const VertexId v : f) FM_FUZZ_CHECK(v >= 0 && v < n);
  }
  for (const PlyFormat format : {PlyFormat::kAscii, PlyFormat::kBinaryLittleEndian}) {
    const Result<TriMesh> again = parse_ply(ply_to_bytes(*mesh, format));
    FM_FUZZ_CHECK(again.ok() && fuzz_ply::same(*mesh, *again));
  }
  return 0;
}
