#include "storage/files/ply.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <system_error>
#include <vector>

namespace fm {
namespace {

namespace fs = std::filesystem;

// ------------------------------------------------------------------------------------------
// Test data, built inline

// Awkward doubles: a decimal that is not exact, a subnormal, the smallest normal, -0, huge.
TriMesh make_tetrahedron() {
  TriMesh m;
  m.vertices = {Vec3(0.1, 1.0 / 3.0, -0.0), Vec3(1e300, 4.9406564584124654e-324, 2.2250738585072014e-308),
                Vec3(-1.5, 0.2, 0.30000000000000004), Vec3(std::numbers::pi, -std::numbers::e, 123456789.123456789)};
  m.faces = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  return m;
}

// n x n grid with seeded pseudo-random heights (seed logged through SCOPED_TRACE by callers).
TriMesh make_grid(int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> height(-0.05, 0.05);
  TriMesh m;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) m.vertices.emplace_back(0.01 * i, 0.01 * j, height(rng));
  }
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const VertexId a = j * n + i, b = a + 1, c = a + n, d = c + 1;
      m.faces.push_back({a, b, d});
      m.faces.push_back({a, d, c});
    }
  }
  return m;
}

bool same_bits(const TriMesh& a, const TriMesh& b) {
  if (a.vertices.size() != b.vertices.size() || a.faces != b.faces) return false;
  for (std::size_t i = 0; i < a.vertices.size(); ++i) {
    if (std::memcmp(a.vertices[i].data(), b.vertices[i].data(), 3 * sizeof(double)) != 0) return false;
  }
  return true;
}

// Little-endian byte builder for hand-made binary bodies.
class Bytes {
 public:
  Bytes& text(std::string_view s) {
    str.append(s);
    return *this;
  }
  Bytes& le(std::uint64_t bits, std::size_t n) {
    for (std::size_t k = 0; k < n; ++k) str.push_back(static_cast<char>(static_cast<unsigned char>(bits >> (8 * k))));
    return *this;
  }
  Bytes& i(std::int64_t v, std::size_t n) { return le(static_cast<std::uint64_t>(v), n); }
  Bytes& f32(float v) {
    std::uint32_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    return le(bits, 4);
  }
  Bytes& f64(double v) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    return le(bits, 8);
  }
  std::string str;
};

std::string ply_text(std::string_view format, std::string_view header_lines, std::string_view body) {
  return "ply\nformat " + std::string(format) + " 1.0\n" + std::string(header_lines) + "end_header\n" +
         std::string(body);
}

std::string ascii_ply(std::string_view header_lines, std::string_view body) {
  return ply_text("ascii", header_lines, body);
}

constexpr std::string_view kTriHeader =
    "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\n";

std::string ascii_tri(std::string_view body) { return ascii_ply(kTriHeader, body); }

// One binary float triangle; `index2` and the face count are parameters for malformed cases.
std::string binary_tri(float x0, std::int64_t index2, std::int64_t count = 3) {
  Bytes b;
  b.text(ply_text("binary_little_endian", kTriHeader, ""));
  b.f32(x0).f32(0).f32(0).f32(1).f32(0).f32(0).f32(0).f32(1).f32(0);
  b.i(count, 1).i(0, 4).i(1, 4).i(index2, 4);  // always 3 indices' bytes: only `count` varies
  return b.str;
}

// ------------------------------------------------------------------------------------------
// Round trips and bytes

TEST(PlyRoundTrip, BinaryIsBitExact) {
  const TriMesh m = make_tetrahedron();
  Result<TriMesh> back = parse_ply(ply_to_bytes(m, PlyFormat::kBinaryLittleEndian));
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(same_bits(m, *back));
  EXPECT_TRUE(std::signbit(back->vertices[0].z()));
}

TEST(PlyRoundTrip, AsciiIsBitExact) {
  const TriMesh m = make_tetrahedron();
  Result<TriMesh> back = parse_ply(ply_to_bytes(m, PlyFormat::kAscii));
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(same_bits(m, *back));
  EXPECT_TRUE(std::signbit(back->vertices[0].z()));
}

TEST(PlyRoundTrip, RandomGridBothFormats) {
  const std::uint32_t seed = 20240611;
  SCOPED_TRACE("seed " + std::to_string(seed));
  const TriMesh m = make_grid(17, seed);
  for (const PlyFormat f : {PlyFormat::kAscii, PlyFormat::kBinaryLittleEndian}) {
    Result<TriMesh> back = parse_ply(ply_to_bytes(m, f));
    ASSERT_TRUE(back.ok()) << back.error().message;
    EXPECT_TRUE(same_bits(m, *back));
  }
}

TEST(PlyRoundTrip, EmptyMesh) {
  for (const PlyFormat f : {PlyFormat::kAscii, PlyFormat::kBinaryLittleEndian}) {
    Result<TriMesh> back = parse_ply(ply_to_bytes(TriMesh{}, f));
    ASSERT_TRUE(back.ok()) << back.error().message;
    EXPECT_EQ(back->num_vertices(), 0U);
    EXPECT_EQ(back->num_faces(), 0U);
  }
}

TEST(PlyBytes, SameMeshGivesSameBytes) {
  for (const PlyFormat f : {PlyFormat::kAscii, PlyFormat::kBinaryLittleEndian}) {
    EXPECT_EQ(ply_to_bytes(make_tetrahedron(), f), ply_to_bytes(make_tetrahedron(), f));
  }
}

TEST(PlyBytes, HeaderDeclaresDoublesAndUcharIntLists) {
  const std::string bytes = ply_to_bytes(make_tetrahedron(), PlyFormat::kBinaryLittleEndian);
  const std::string header = bytes.substr(0, bytes.find("end_header\n") + 11);
  EXPECT_EQ(header.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0U);
  EXPECT_NE(header.find("element vertex 4\nproperty double x\nproperty double y\nproperty double z\n"),
            std::string::npos);
  EXPECT_NE(header.find("element face 4\nproperty list uchar int vertex_indices\n"), std::string::npos);
  EXPECT_EQ(bytes.size(), header.size() + 4 * 24 + 4 * 13);
}

TEST(PlyBytes, BinaryBodyIsLittleEndianOnAnyHost) {
  TriMesh m;
  m.vertices = {Vec3(1.0, -2.0, 0.5), Vec3(0, 0, 0), Vec3(0, 0, 0)};
  m.faces = {{0, 1, 258}};  // 258 = 0x0102: byte order is visible
  const std::string bytes = ply_to_bytes(m, PlyFormat::kBinaryLittleEndian);
  const std::string body = bytes.substr(bytes.find("end_header\n") + 11);
  Bytes expect;
  expect.le(0x3FF0000000000000ULL, 8).le(0xC000000000000000ULL, 8).le(0x3FE0000000000000ULL, 8);
  expect.str.append(48, '\0');
  expect.le(3, 1).le(0, 4).le(1, 4).text(std::string("\x02\x01\x00\x00", 4));
  EXPECT_EQ(body, expect.str);
}

// ------------------------------------------------------------------------------------------
// Accepted variants

TEST(PlyRead, BinaryFloatVertices) {
  Result<TriMesh> m = parse_ply(binary_tri(0.25f, 2));
  ASSERT_TRUE(m.ok()) << m.error().message;
  ASSERT_EQ(m->num_vertices(), 3U);
  EXPECT_EQ(m->vertices[0], Vec3(0.25, 0, 0));
  EXPECT_EQ(m->vertices[2], Vec3(0, 1, 0));
  ASSERT_EQ(m->num_faces(), 1U);
  EXPECT_EQ(m->faces[0], (Face{0, 1, 2}));
}

TEST(PlyRead, AsciiFloat32AndFloat64Names) {
  const std::string text = ascii_ply(
      "element vertex 3\nproperty float32 x\nproperty float64 y\nproperty double z\n"
      "element face 1\nproperty list uint8 int32 vertex_indices\n",
      "0.5 -1 +2\n1e-3 0 0\n0 1 0\n3 0 1 2\n");
  Result<TriMesh> m = parse_ply(text);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->vertices[0], Vec3(0.5, -1, 2));
  EXPECT_EQ(m->vertices[1], Vec3(1e-3, 0, 0));
}

TEST(PlyRead, BinaryExtraPropertiesOfEveryTypeAreSkipped) {
  const std::string header =
      "element vertex 2\n"
      "property uchar red\nproperty double z\nproperty char a\nproperty short b\nproperty float32 y\n"
      "property list uint short tex\nproperty ushort c\nproperty int d\nproperty float x\nproperty uint e\n"
      "property int8 f\nproperty uint8 g\nproperty int16 h\nproperty uint16 i\nproperty int32 j\n"
      "property uint32 k\nproperty float l\nproperty float64 m\nproperty list char double n\n"
      "element face 1\nproperty uchar flags\nproperty list int uint vertex_indices\nproperty float quality\n";
  Bytes b;
  b.text(ply_text("binary_little_endian", header, ""));
  for (int v = 0; v < 2; ++v) {
    b.i(200, 1).f64(3.0 + v).i(-5, 1).i(-300, 2).f32(2.0f + static_cast<float>(v));
    b.i(2, 4).i(7, 2).i(-8, 2);  // tex: two shorts
    b.i(65000, 2).i(-70000, 4).f32(1.0f + static_cast<float>(v)).i(4000000000, 4);
    b.i(-1, 1).i(255, 1).i(-2, 2).i(3, 2).i(-4, 4).i(5, 4).f32(6.5f).f64(-7.25);
    b.i(1, 1).f64(9.0);  // n: one double
  }
  b.i(9, 1).i(3, 4).i(0, 4).i(1, 4).i(1, 4).f32(0.5f);
  Result<TriMesh> m = parse_ply(b.str);
  ASSERT_TRUE(m.ok()) << m.error().message;
  ASSERT_EQ(m->num_vertices(), 2U);
  EXPECT_EQ(m->vertices[0], Vec3(1, 2, 3));
  EXPECT_EQ(m->vertices[1], Vec3(2, 3, 4));
  ASSERT_EQ(m->num_faces(), 1U);
  EXPECT_EQ(m->faces[0], (Face{0, 1, 1}));
}

TEST(PlyRead, AsciiExtraPropertiesAndListsAreSkipped) {
  const std::string text = ascii_ply(
      "element vertex 3\nproperty float nx\nproperty float x\nproperty list uchar float uv\n"
      "property float y\nproperty uchar red\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nproperty int flags\n",
      "9 0 2 0.5 0.5 0 255 0\n9 1 0 0 200 0\n9 0 3 1 1 1 1 1 0\n3 0 1 2 -7\n");
  Result<TriMesh> m = parse_ply(text);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->vertices[0], Vec3(0, 0, 0));
  EXPECT_EQ(m->vertices[1], Vec3(1, 0, 0));
  EXPECT_EQ(m->vertices[2], Vec3(0, 1, 0));
  EXPECT_EQ(m->faces[0], (Face{0, 1, 2}));
}

TEST(PlyRead, VertexIndexName) {
  const std::string text = ascii_ply(
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_index\n",
      "0 0 0\n1 0 0\n0 1 0\n3 2 1 0\n");
  Result<TriMesh> m = parse_ply(text);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->faces[0], (Face{2, 1, 0}));
}

TEST(PlyRead, EveryIntegerCountAndIndexType) {
  const std::vector<std::pair<std::string, std::size_t>> types = {
      {"char", 1},  {"uchar", 1},  {"int8", 1}, {"uint8", 1}, {"short", 2}, {"ushort", 2},
      {"int16", 2}, {"uint16", 2}, {"int", 4},  {"uint", 4},  {"int32", 4}, {"uint32", 4}};
  for (const auto& [count_name, count_size] : types) {
    for (const auto& [index_name, index_size] : types) {
      SCOPED_TRACE(count_name + " " + index_name);
      Bytes b;
      b.text(ply_text("binary_little_endian",
                      "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                      "element face 1\nproperty list " +
                          count_name + " " + index_name + " vertex_indices\n",
                      ""));
      for (int v = 0; v < 4; ++v) b.f32(static_cast<float>(v)).f32(0).f32(0);
      b.i(4, count_size).i(3, index_size).i(2, index_size).i(1, index_size).i(0, index_size);
      Result<TriMesh> m = parse_ply(b.str);
      ASSERT_TRUE(m.ok()) << m.error().message;
      EXPECT_EQ(m->faces, (std::vector<Face>{{3, 2, 1}, {3, 1, 0}}));
    }
  }
}

// Documented: a polygon v0..v(n-1) becomes the fan (v0, v(k-1), v(k)), k = 2..n-1.
TEST(PlyRead, PolygonsAreTriangulatedAsFan) {
  const std::string header =
      "element vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 3\nproperty list uchar int vertex_indices\n";
  const std::string text = ascii_ply(header, "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 2 0\n4 0 1 2 3\n5 0 1 2 4 3\n3 4 3 2\n");
  const std::vector<Face> expected = {{0, 1, 2}, {0, 2, 3}, {0, 1, 2}, {0, 2, 4}, {0, 4, 3}, {4, 3, 2}};
  Result<TriMesh> m = parse_ply(text);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->faces, expected);

  Bytes b;
  b.text(ply_text("binary_little_endian", header, ""));
  for (const Vec3& p : m->vertices) b.f32(static_cast<float>(p.x())).f32(static_cast<float>(p.y())).f32(0);
  b.i(4, 1).i(0, 4).i(1, 4).i(2, 4).i(3, 4);
  b.i(5, 1).i(0, 4).i(1, 4).i(2, 4).i(4, 4).i(3, 4);
  b.i(3, 1).i(4, 4).i(3, 4).i(2, 4);
  Result<TriMesh> mb = parse_ply(b.str);
  ASSERT_TRUE(mb.ok()) << mb.error().message;
  EXPECT_EQ(mb->faces, expected);
}

constexpr std::string_view kManyElementsHeader =
    "element material 2\nproperty uchar r\nproperty list uchar uchar name\n"
    "element vertex 3\nproperty double x\nproperty double y\nproperty double z\n"
    "element edge 2\nproperty int vertex1\nproperty int vertex2\nproperty uchar red\n"
    "element face 1\nproperty list uchar int vertex_indices\n"
    "element extra 1\nproperty list int double values\n"
    "element empty 7\n";

TEST(PlyRead, OtherElementsSkippedAscii) {
  const std::string text =
      ascii_ply(kManyElementsHeader, "1 3 65 66 67\n2 0\n0 0 0\n1 0 0\n0 1 0\n0 1 255\n1 2 0\n3 0 1 2\n4 1 2 3 4\n");
  Result<TriMesh> m = parse_ply(text);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->num_vertices(), 3U);
  EXPECT_EQ(m->vertices[1], Vec3(1, 0, 0));
  EXPECT_EQ(m->faces, (std::vector<Face>{{0, 1, 2}}));
}

TEST(PlyRead, OtherElementsSkippedBinary) {
  Bytes b;
  b.text(ply_text("binary_little_endian", kManyElementsHeader, ""));
  b.i(1, 1).i(3, 1).text("ABC").i(2, 1).i(0, 1);                     // material
  b.f64(0).f64(0).f64(0).f64(1).f64(0).f64(0).f64(0).f64(1).f64(0);  // vertex
  b.i(0, 4).i(1, 4).i(255, 1).i(1, 4).i(2, 4).i(0, 1);               // edge
  b.i(3, 1).i(0, 4).i(1, 4).i(2, 4);                                 // face
  b.i(4, 4).f64(1).f64(2).f64(3).f64(4);                             // extra
  Result<TriMesh> m = parse_ply(b.str);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->vertices[2], Vec3(0, 1, 0));
  EXPECT_EQ(m->faces, (std::vector<Face>{{0, 1, 2}}));
}

TEST(PlyRead, FacesMayComeBeforeVertices) {
  const std::string text = ascii_ply(
      "element face 1\nproperty list uchar int vertex_indices\n"
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n",
      "3 0 1 2\n0 0 0\n1 0 0\n0 1 0\n");
  Result<TriMesh> m = parse_ply(text);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->faces, (std::vector<Face>{{0, 1, 2}}));
  EXPECT_EQ(m->vertices[2], Vec3(0, 1, 0));
}

TEST(PlyRead, CommentsObjInfoCrlfBlankLinesAndTrailingWhitespace) {
  const std::string text =
      "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nobj_info scanner 7\r\n"
      "element vertex 3\r\nproperty float x\r\nproperty float y\r\ncomment between properties\r\n"
      "property float z\r\nelement face 1\r\nproperty list uchar int vertex_indices\r\nend_header\r\n"
      "0 0 0\r\n\r\n  1\t0 0  \r\n0 1 0\r\n3 0 1 2\r\n\r\n  \n";
  Result<TriMesh> m = parse_ply(text);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->vertices[1], Vec3(1, 0, 0));
  EXPECT_EQ(m->faces, (std::vector<Face>{{0, 1, 2}}));
}

TEST(PlyRead, LastLineWithoutNewline) {
  Result<TriMesh> m = parse_ply(ascii_tri("0 0 0\n1 0 0\n0 1 0\n3 0 1 2"));
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->num_faces(), 1U);
}

TEST(PlyRead, NoFaceElementGivesPointCloud) {
  const std::string text =
      ascii_ply("element vertex 2\nproperty float x\nproperty float y\nproperty float z\n", "1 2 3\n4 5 6\n");
  Result<TriMesh> m = parse_ply(text);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->num_vertices(), 2U);
  EXPECT_EQ(m->num_faces(), 0U);
}

// ------------------------------------------------------------------------------------------
// Malformed input: every case fails with a one-line message containing a specific word.

struct BadCase {
  std::string name;
  std::string bytes;
  ErrorCode code;
  std::string word;
};

void expect_failure(const BadCase& c) {
  SCOPED_TRACE(c.name);
  Result<TriMesh> m = parse_ply(c.bytes);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.error().code, c.code) << m.error().message;
  EXPECT_NE(m.error().message.find(c.word), std::string::npos) << m.error().message;
  EXPECT_EQ(m.error().message.rfind("ply: ", 0), 0U) << m.error().message;
  EXPECT_EQ(m.error().message.find('\n'), std::string::npos) << m.error().message;
}

constexpr std::string_view kXyz = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
constexpr std::string_view kTriBody = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";

TEST(PlyMalformed, Header) {
  constexpr ErrorCode kP = ErrorCode::kParse;
  const std::vector<BadCase> cases = {
      {"not ply", "hello world\n", kP, "not a PLY"},
      {"empty", "", kP, "not a PLY"},
      {"plyx", "plyx\nformat ascii 1.0\nend_header\n", kP, "not a PLY"},
      {"no end_header", "ply\nformat ascii 1.0\nelement vertex 0\n", kP, "end_header"},
      {"endless header", "ply\ncomment " + std::string(kPlyMaxHeaderBytes + 10, 'a') + "\nend_header\n", kP,
       "end_header"},
      {"end_header words", "ply\nformat ascii 1.0\nelement vertex 0\nend_header now\n", kP, "end_header"},
      {"no format", "ply\nelement vertex 0\nend_header\n", kP, "format"},
      {"two formats", "ply\nformat ascii 1.0\nformat ascii 1.0\nelement vertex 0\nend_header\n", kP, "format"},
      {"unknown format", ply_text("utf8", kXyz, ""), kP, "unknown format"},
      {"version", "ply\nformat ascii 2.0\n" + std::string(kXyz) + "end_header\n", ErrorCode::kUnsupported, "version"},
      {"big endian", ply_text("binary_big_endian", kXyz, std::string(36, '\0')), ErrorCode::kUnsupported,
       "binary_big_endian"},
      {"unknown keyword", ascii_ply("colour red\n", ""), kP, "unknown keyword"},
      {"property first", ascii_ply("property float x\n" + std::string(kXyz), ""), kP, "before any element"},
      {"unknown type", ascii_ply("element vertex 0\nproperty real x\n", ""), kP, "type 'real'"},
      {"bad list line", ascii_ply("element vertex 0\nproperty list uchar x\n", ""), kP, "property list"},
      {"float count type",
       ascii_ply(std::string(kXyz) + "element face 0\nproperty list float int vertex_indices\n", ""), kP, "count type"},
      {"duplicate element", ascii_ply(std::string(kXyz) + "element vertex 1\n", kTriBody), kP, "duplicate element"},
      {"duplicate property", ascii_ply(std::string(kXyz) + "property float x\n", ""), kP, "already has"},
      {"negative count", ascii_ply("element vertex -3\n", ""), kP, "count '-3'"},
      {"huge count", ascii_ply("element vertex 99999999999999999999999\n", ""), kP, "count"},
      {"missing x", ascii_ply("element vertex 0\nproperty float y\nproperty float z\n", ""), kP, "'x'"},
      {"missing z", ascii_ply("element vertex 0\nproperty float x\nproperty float y\n", ""), kP, "'z'"},
      {"int coordinate", ascii_ply("element vertex 0\nproperty int x\nproperty float y\nproperty float z\n", ""),
       ErrorCode::kUnsupported, "only float and double"},
      {"list coordinate",
       ascii_ply("element vertex 0\nproperty list uchar float x\nproperty float y\nproperty float z\n", ""), kP,
       "list"},
      {"no vertex element", ascii_ply("element face 0\nproperty list uchar int vertex_indices\n", ""), kP,
       "element vertex"},
      {"no face list", ascii_ply(std::string(kXyz) + "element face 1\nproperty int other\n", kTriBody), kP,
       "vertex_indices"},
      {"face list is scalar", ascii_ply(std::string(kXyz) + "element face 1\nproperty int vertex_indices\n", kTriBody),
       kP, "not a list"},
      {"float indices",
       ascii_ply(std::string(kXyz) + "element face 1\nproperty list uchar float vertex_indices\n", kTriBody),
       ErrorCode::kUnsupported, "index type"},
  };
  for (const BadCase& c : cases) expect_failure(c);
}

TEST(PlyMalformed, AbsurdCountsAreRefusedBeforeAllocating) {
  constexpr ErrorCode kR = ErrorCode::kOutOfRange;
  const std::vector<BadCase> cases = {
      {"vertices", ascii_ply("element vertex 4000000000\n", ""), kR,
       "ply: header declares 4000000000 vertices, which exceeds the limit of 50000000"},
      {"faces", ascii_ply(std::string(kXyz) + "element face 60000000\n", ""), kR, "faces, which exceeds the limit"},
      {"edges", ascii_ply(std::string(kXyz) + "element edge 18446744073709551615\n", ""), kR, "'edge' elements"},
      // Within the limits but more than the body could hold: refused by the byte check.
      {"binary vertices",
       ply_text("binary_little_endian",
                "element vertex 40000000\nproperty float x\nproperty float y\nproperty float z\n",
                std::string(120, '\0')),
       ErrorCode::kParse, "ends too early"},
      {"binary faces",
       ply_text("binary_little_endian",
                std::string(kXyz) + "element face 49999999\nproperty list uchar int vertex_indices\n",
                std::string(36, '\0')),
       ErrorCode::kParse, "ends too early"},
      {"ascii vertices",
       ascii_ply("element vertex 40000000\nproperty float x\nproperty float y\nproperty float z\n", "0 0 0\n"),
       ErrorCode::kParse, "ends too early"},
  };
  for (const BadCase& c : cases) expect_failure(c);
}

TEST(PlyMalformed, AsciiBody) {
  constexpr ErrorCode kP = ErrorCode::kParse;
  const std::vector<BadCase> cases = {
      {"truncated", ascii_tri("0.000000 0.000000 0.000000\n1.000000 0.000000 0.000000\n"), kP,
       "file ends after 2 of 3 vertices"},
      {"no face", ascii_tri("0.000000 0.000000 0.000000\n1.000000 0.000000 0.000000\n0.0000 1.0000 0.0000\n"), kP,
       "file ends after 0 of 1 faces"},
      {"short line", ascii_tri("0 0 0\n1 0\n0 1 0 0 0 0 0\n3 0 1 2\n"), kP, "vertex 1: line ends inside property 'z'"},
      {"long line", ascii_tri("0 0 0\n1 0 0 7\n0 1 0\n3 0 1 2\n"), kP, "more values"},
      {"long face line", ascii_tri("0 0 0\n1 0 0\n0 1 0\n3 0 1 2 2\n"), kP, "more values"},
      {"bad token", ascii_tri("0 0 0\n1 abc 0\n0 1 0\n3 0 1 2\n"), kP, "'abc' is not a valid float"},
      {"nan", ascii_tri("0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n"), kP, "vertex 1: coordinate 'y' is not finite"},
      {"inf", ascii_tri("0 0 0\n1 0 0\n0 1 inf\n3 0 1 2\n"), kP, "not finite"},
      {"-inf", ascii_tri("-inf 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"), kP, "not finite"},
      {"overflow", ascii_tri("1e999 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"), kP, "not a valid"},
      {"negative index", ascii_tri("0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n"), kP, "negative"},
      {"index too big", ascii_tri("0 0 0\n1 0 0\n0 1 0\n3 0 1 900\n"), kP,
       "face 0: references vertex 900 but the file has 3 vertices"},
      {"two indices", ascii_tri("0.0 0.0 0.0\n1 0 0\n0 1 0\n2 0 1\n"), kP, "has 2 entries; a face needs at least 3"},
      {"count too big for uchar", ascii_tri("0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n"), kP, "not a valid uchar"},
      {"index not integer", ascii_tri("0 0 0\n1 0 0\n0 1 0\n3 0 1 2.0\n"), kP, "not a valid int"},
      {"face line short", ascii_tri("0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n"), kP, "line ends inside"},
      {"trailing garbage", ascii_tri(std::string(kTriBody) + "junk\n"), kP, "after the last element"},
      {"too few declared",
       ascii_ply("element vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
                 "element face 1\nproperty list uchar int vertex_indices\n",
                 kTriBody),
       kP, "face 0"},
      {"negative skipped list",
       ascii_ply("element vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                 "property list char float uv\n",
                 "0 0 0 -1\n"),
       kP, "negative count"},
  };
  for (const BadCase& c : cases) expect_failure(c);
}

TEST(PlyMalformed, BinaryBody) {
  constexpr ErrorCode kP = ErrorCode::kParse;
  const std::string good = binary_tri(0, 2);
  std::string huge_list = binary_tri(0, 2);
  huge_list.replace(huge_list.size() - 13, 1, 1, '\xff');  // uchar count 255, 12 bytes follow
  Bytes uint_count;
  uint_count.text(ply_text("binary_little_endian",
                           std::string(kXyz) + "element face 1\nproperty list uint int vertex_indices\n", ""));
  uint_count.str.append(36, '\0');
  uint_count.i(4000000000, 4).i(0, 4).i(1, 4).i(2, 4);
  Bytes neg_list;
  neg_list.text(ply_text("binary_little_endian", std::string(kXyz) + "property list int uchar uv\n", ""));
  for (int v = 0; v < 3; ++v) neg_list.f32(0).f32(0).f32(0).i(-1, 4);
  const std::vector<BadCase> cases = {
      {"truncated", good.substr(0, good.size() - 5), kP, "file ends"},
      {"trailing byte", good + "x", kP, "after the last element"},
      {"nan", binary_tri(std::numeric_limits<float>::quiet_NaN(), 2), kP, "vertex 0: coordinate 'x' is not finite"},
      {"inf", binary_tri(std::numeric_limits<float>::infinity(), 2), kP, "not finite"},
      {"negative index", binary_tri(0, -7), kP, "references vertex -7 (negative index)"},
      {"index too big", binary_tri(0, 3), kP, "references vertex 3 but the file has 3 vertices"},
      {"two indices", binary_tri(0, 2, 2), kP, "has 2 entries; a face needs at least 3"},
      {"zero indices", binary_tri(0, 2, 0), kP, "has 0 entries"},
      {"list longer than file", huge_list, kP, "file ends after 0 of 1 faces"},
      {"uint count", uint_count.str, kP, "file ends after 0 of 1 faces"},
      {"negative list count", neg_list.str, kP, "negative count -1"},
  };
  for (const BadCase& c : cases) expect_failure(c);
}

TEST(PlyMalformed, EveryBinaryPrefixFails) {
  TriMesh m = make_grid(4, 7);
  const std::string bytes = ply_to_bytes(m, PlyFormat::kBinaryLittleEndian);
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    Result<TriMesh> r = parse_ply(std::string_view(bytes).substr(0, n));
    ASSERT_FALSE(r.ok()) << "prefix " << n;
  }
}

TEST(PlyMalformed, EveryAsciiPrefixIsHandled) {
  const std::string bytes = ply_to_bytes(make_grid(3, 7), PlyFormat::kAscii);
  const std::size_t body = bytes.find("end_header\n") + 11;
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    Result<TriMesh> r = parse_ply(std::string_view(bytes).substr(0, n));
    if (n < body) {
      EXPECT_FALSE(r.ok()) << "prefix " << n;
    } else if (r.ok()) {  // a cut may only drop the final newline
      EXPECT_EQ(r->num_faces(), 8U) << "prefix " << n;
    }
  }
}

// Random byte corruption never crashes, and whatever parses is a valid mesh. FM_TEST_SEED= replays.
TEST(PlyMalformed, RandomCorruptionIsHandled) {
  const char* env = std::getenv("FM_TEST_SEED");
  const std::uint32_t seed = env != nullptr ? static_cast<std::uint32_t>(std::strtoul(env, nullptr, 10)) : 12345U;
  std::printf("PlyMalformed.RandomCorruptionIsHandled seed %u (FM_TEST_SEED=%u reproduces)\n", seed, seed);
  std::mt19937 rng(seed);
  const TriMesh m = make_grid(4, 3);
  for (const PlyFormat f : {PlyFormat::kAscii, PlyFormat::kBinaryLittleEndian}) {
    const std::string good = ply_to_bytes(m, f);
    std::uniform_int_distribution<std::size_t> at(0, good.size() - 1);
    std::uniform_int_distribution<int> byte(0, 255);
    for (int trial = 0; trial < 3000; ++trial) {
      std::string bad = good;
      for (int k = 0; k < 1 + trial % 4; ++k) bad[at(rng)] = static_cast<char>(byte(rng));
      Result<TriMesh> r = parse_ply(bad);
      if (!r.ok()) continue;
      for (const Vec3& p : r->vertices) ASSERT_TRUE(p.allFinite());
      for (const Face& face : r->faces) {
        for (const VertexId id : face) ASSERT_TRUE(id >= 0 && static_cast<std::size_t>(id) < r->num_vertices());
      }
    }
  }
}

// ------------------------------------------------------------------------------------------
// Files

class PlyFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::temp_directory_path() / ("fm_ply_test_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }
  static std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }
  fs::path dir_;
};

TEST_F(PlyFileTest, WriteThenReadBothFormats) {
  const TriMesh m = make_tetrahedron();
  for (const PlyFormat f : {PlyFormat::kAscii, PlyFormat::kBinaryLittleEndian}) {
    const fs::path p = dir_ / "mesh.ply";
    Status st = write_ply(p, m, f);
    ASSERT_TRUE(st.ok()) << st.error().message;
    EXPECT_EQ(slurp(p), ply_to_bytes(m, f));
    Result<TriMesh> back = read_ply(p);
    ASSERT_TRUE(back.ok()) << back.error().message;
    EXPECT_TRUE(same_bits(m, *back));
  }
  EXPECT_EQ(entries(), std::vector<std::string>{"mesh.ply"});  // no temp file left behind
}

TEST_F(PlyFileTest, DefaultFormatIsBinary) {
  ASSERT_TRUE(write_ply(dir_ / "m.ply", make_tetrahedron()).ok());
  EXPECT_EQ(slurp(dir_ / "m.ply"), ply_to_bytes(make_tetrahedron(), PlyFormat::kBinaryLittleEndian));
}

TEST_F(PlyFileTest, WriteIntoMissingDirectoryFails) {
  const fs::path p = dir_ / "no_such_dir" / "mesh.ply";
  Status st = write_ply(p, make_tetrahedron());
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().code, ErrorCode::kIo);
  EXPECT_NE(st.error().message.find("No such file or directory"), std::string::npos) << st.error().message;
  EXPECT_EQ(st.error().message.find('\n'), std::string::npos);
  EXPECT_FALSE(fs::exists(p));
  EXPECT_EQ(entries(), std::vector<std::string>{});
}

// rename() cannot replace a directory: the write fails after the temp file was written.
TEST_F(PlyFileTest, FailedRenameLeavesTargetAndRemovesTemp) {
  const fs::path target = dir_ / "mesh.ply";
  fs::create_directory(target);
  std::ofstream(target / "keep.txt") << "keep";
  Status st = write_ply(target, make_tetrahedron());
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().code, ErrorCode::kIo);
  EXPECT_NE(st.error().message.find("rename"), std::string::npos) << st.error().message;
  EXPECT_TRUE(fs::is_directory(target));
  EXPECT_EQ(slurp(target / "keep.txt"), "keep");
  EXPECT_EQ(entries(), std::vector<std::string>{"mesh.ply"});
}

TEST_F(PlyFileTest, InvalidMeshIsNotWrittenAndTargetIsUntouched) {
  const fs::path p = dir_ / "mesh.ply";
  ASSERT_TRUE(write_ply(p, make_tetrahedron(), PlyFormat::kAscii).ok());
  const std::string before = slurp(p);
  TriMesh nan_mesh = make_tetrahedron();
  nan_mesh.vertices[2].y() = std::numeric_limits<double>::quiet_NaN();
  TriMesh bad_index = make_tetrahedron();
  bad_index.faces[1][2] = 4;
  for (const TriMesh& bad : {nan_mesh, bad_index}) {
    Status st = write_ply(p, bad);
    ASSERT_FALSE(st.ok());
    EXPECT_EQ(st.error().code, ErrorCode::kInvalidArgument);
  }
  EXPECT_EQ(slurp(p), before);
  EXPECT_EQ(entries(), std::vector<std::string>{"mesh.ply"});
}

TEST_F(PlyFileTest, OverwriteReplacesContent) {
  const fs::path p = dir_ / "mesh.ply";
  ASSERT_TRUE(write_ply(p, make_grid(5, 1)).ok());
  ASSERT_TRUE(write_ply(p, make_tetrahedron()).ok());
  Result<TriMesh> back = read_ply(p);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(same_bits(*back, make_tetrahedron()));
}

TEST_F(PlyFileTest, ReadErrors) {
  Result<TriMesh> missing = read_ply(dir_ / "absent.ply");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, ErrorCode::kIo);
  EXPECT_NE(missing.error().message.find("No such file"), std::string::npos) << missing.error().message;

  Result<TriMesh> directory = read_ply(dir_);
  ASSERT_FALSE(directory.ok());
  EXPECT_EQ(directory.error().code, ErrorCode::kIo);
  EXPECT_NE(directory.error().message.find("not a regular file"), std::string::npos) << directory.error().message;

  const fs::path bad = dir_ / "bad.ply";
  std::ofstream(bad) << ascii_tri("0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n");
  Result<TriMesh> parsed = read_ply(bad);
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.error().code, ErrorCode::kParse);
  EXPECT_NE(parsed.error().message.find("bad.ply': face 0: references vertex 9"), std::string::npos)
      << parsed.error().message;
}

TEST_F(PlyFileTest, FileLargerThanLimitIsRefusedWithoutReading) {
  const fs::path p = dir_ / "huge.ply";
  std::ofstream(p) << "ply\n";
  fs::resize_file(p, kPlyMaxFileBytes + 1);  // sparse: costs no disk
  Result<TriMesh> r = read_ply(p);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kOutOfRange);
  EXPECT_NE(r.error().message.find("exceeds the limit"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace fm
