#include "storage/files/ply.h"

#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <new>
#include <optional>
#include <system_error>
#include <vector>

#include "storage/files/atomic_write.h"

namespace fm {
namespace {

// ---------------------------------------------------------------------------------------------
// Scalar types

enum class ScalarType : std::uint8_t { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

struct ScalarName {
  std::string_view name;
  ScalarType type;
};

constexpr std::array<ScalarName, 16> kScalarNames{{
    {"char", ScalarType::kInt8},
    {"int8", ScalarType::kInt8},
    {"uchar", ScalarType::kUint8},
    {"uint8", ScalarType::kUint8},
    {"short", ScalarType::kInt16},
    {"int16", ScalarType::kInt16},
    {"ushort", ScalarType::kUint16},
    {"uint16", ScalarType::kUint16},
    {"int", ScalarType::kInt32},
    {"int32", ScalarType::kInt32},
    {"uint", ScalarType::kUint32},
    {"uint32", ScalarType::kUint32},
    {"float", ScalarType::kFloat32},
    {"float32", ScalarType::kFloat32},
    {"double", ScalarType::kFloat64},
    {"float64", ScalarType::kFloat64},
}};

std::optional<ScalarType> scalar_type_named(std::string_view name) {
  for (const ScalarName& s : kScalarNames) {
    if (s.name == name) return s.type;
  }
  return std::nullopt;
}

std::string type_name(ScalarType t) {
  switch (t) {
    case ScalarType::kInt8:
      return "char";
    case ScalarType::kUint8:
      return "uchar";
    case ScalarType::kInt16:
      return "short";
    case ScalarType::kUint16:
      return "ushort";
    case ScalarType::kInt32:
      return "int";
    case ScalarType::kUint32:
      return "uint";
    case ScalarType::kFloat32:
      return "float";
    case ScalarType::kFloat64:
      return "double";
  }
  return "?";
}

std::size_t scalar_size(ScalarType t) noexcept {
  switch (t) {
    case ScalarType::kInt8:
    case ScalarType::kUint8:
      return 1;
    case ScalarType::kInt16:
    case ScalarType::kUint16:
      return 2;
    case ScalarType::kInt32:
    case ScalarType::kUint32:
    case ScalarType::kFloat32:
      return 4;
    case ScalarType::kFloat64:
      return 8;
  }
  return 8;
}

bool is_float(ScalarType t) noexcept { return t == ScalarType::kFloat32 || t == ScalarType::kFloat64; }

// Inclusive value range of an integer type (for ASCII tokens).
std::array<std::int64_t, 2> int_range(ScalarType t) noexcept {
  switch (t) {
    case ScalarType::kInt8:
      return {-128, 127};
    case ScalarType::kUint8:
      return {0, 255};
    case ScalarType::kInt16:
      return {-32768, 32767};
    case ScalarType::kUint16:
      return {0, 65535};
    case ScalarType::kInt32:
      return {std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max()};
    default:
      return {0, std::numeric_limits<std::uint32_t>::max()};
  }
}

// Little-endian bytes -> value, byte by byte: the same result on any host.
std::uint64_t load_le(const char* p, std::size_t n) noexcept {
  std::uint64_t bits = 0;
  for (std::size_t k = 0; k < n; ++k) bits |= std::uint64_t{static_cast<unsigned char>(p[k])} << (8 * k);
  return bits;
}

double decode_float(ScalarType t, std::uint64_t bits) noexcept {
  if (t == ScalarType::kFloat32) {
    const auto bits32 = static_cast<std::uint32_t>(bits);
    float f = 0;
    std::memcpy(&f, &bits32, sizeof f);
    return f;
  }
  double d = 0;
  std::memcpy(&d, &bits, sizeof d);
  return d;
}

std::int64_t decode_int(ScalarType t, std::uint64_t bits) noexcept {
  switch (t) {
    case ScalarType::kInt8:
      return static_cast<std::int8_t>(static_cast<std::uint8_t>(bits));
    case ScalarType::kInt16:
      return static_cast<std::int16_t>(static_cast<std::uint16_t>(bits));
    case ScalarType::kInt32:
      return static_cast<std::int32_t>(static_cast<std::uint32_t>(bits));
    default:
      return static_cast<std::int64_t>(bits);  // unsigned: already zero-extended
  }
}

void append_le(std::string& out, std::uint64_t bits, std::size_t n) {
  for (std::size_t k = 0; k < n; ++k) out.push_back(static_cast<char>(static_cast<unsigned char>(bits >> (8 * k))));
}

// ---------------------------------------------------------------------------------------------
// Header model

enum class Role : std::uint8_t { kSkip, kX, kY, kZ, kIndices };
enum class ElementKind : std::uint8_t { kVertex, kFace, kOther };
enum class Encoding : std::uint8_t { kAscii, kBinaryLe };

struct Property {
  std::string name;
  ScalarType type = ScalarType::kFloat32;  // the scalar's type, or a list's item type
  bool is_list = false;
  ScalarType count_type = ScalarType::kUint8;  // lists only
  Role role = Role::kSkip;
};

struct Element {
  std::string name;
  ElementKind kind = ElementKind::kOther;
  std::uint64_t count = 0;
  std::vector<Property> properties;
};

struct Header {
  std::optional<Encoding> encoding;
  std::vector<Element> elements;
  std::size_t body_offset = 0;  // first byte after "end_header\n"
  std::size_t body_line = 0;    // 1-based line number of that byte (ASCII messages)
};

// Untrusted text in a one-line message: at most 32 characters, control bytes as '?'.
std::string printable(std::string_view text) {
  std::string out(text.substr(0, 32));
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  }
  if (text.size() > 32) out += "...";
  return out;
}

std::string plural(const Element& el) {
  if (el.kind == ElementKind::kVertex) return "vertices";
  if (el.kind == ElementKind::kFace) return "faces";
  return "'" + printable(el.name) + "' elements";
}

std::string singular(const Element& el) {
  return el.kind == ElementKind::kOther ? "'" + printable(el.name) + "' element" : el.name;
}

bool is_space(char c) noexcept { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    std::size_t j = i;
    while (j < line.size() && !is_space(line[j])) ++j;
    if (j > i) words.push_back(line.substr(i, j - i));
    i = j;
  }
  return words;
}

Error header_error(ErrorCode code, std::size_t line_no, const std::string& what) {
  return make_error(code, "ply: header line " + std::to_string(line_no) + ": " + what);
}

// ---------------------------------------------------------------------------------------------
// Header parsing

using Words = std::vector<std::string_view>;

Status parse_format(const Words& w, std::size_t line_no, Header& h) {
  if (w.size() != 3)
    return header_error(ErrorCode::kParse, line_no, "expected 'format <ascii|binary_little_endian> 1.0'");
  if (h.encoding) return header_error(ErrorCode::kParse, line_no, "second format line");
  if (w[1] == "binary_big_endian") {
    return header_error(ErrorCode::kUnsupported, line_no,
                        "format binary_big_endian is not supported (convert to binary_little_endian or ascii)");
  }
  if (w[1] == "ascii") {
    h.encoding = Encoding::kAscii;
  } else if (w[1] == "binary_little_endian") {
    h.encoding = Encoding::kBinaryLe;
  } else {
    return header_error(ErrorCode::kParse, line_no, "unknown format '" + printable(w[1]) + "'");
  }
  if (w[2] != "1.0") {
    return header_error(ErrorCode::kUnsupported, line_no,
                        "format version '" + printable(w[2]) + "' is not supported (only 1.0)");
  }
  return {};
}

std::uint64_t element_limit(ElementKind kind) noexcept {
  if (kind == ElementKind::kVertex) return kPlyMaxVertices;
  if (kind == ElementKind::kFace) return kPlyMaxFaces;
  return kPlyMaxOtherElements;
}

Status parse_element(const Words& w, std::size_t line_no, Header& h) {
  if (w.size() != 3) return header_error(ErrorCode::kParse, line_no, "expected 'element <name> <count>'");
  Element el;
  el.name = std::string(w[1]);
  el.kind = el.name == "vertex" ? ElementKind::kVertex : el.name == "face" ? ElementKind::kFace : ElementKind::kOther;
  for (const Element& other : h.elements) {
    if (other.name == el.name)
      return header_error(ErrorCode::kParse, line_no, "duplicate element '" + printable(el.name) + "'");
  }
  const auto [end, ec] = std::from_chars(w[2].data(), w[2].data() + w[2].size(), el.count);
  if (ec != std::errc{} || end != w[2].data() + w[2].size()) {
    return header_error(
        ErrorCode::kParse, line_no,
        "count '" + printable(w[2]) + "' of element '" + printable(el.name) + "' is not a non-negative integer");
  }
  if (el.count > element_limit(el.kind)) {
    return make_error(ErrorCode::kOutOfRange, "ply: header declares " + std::to_string(el.count) + " " + plural(el) +
                                                  ", which exceeds the limit of " +
                                                  std::to_string(element_limit(el.kind)));
  }
  h.elements.push_back(std::move(el));
  return {};
}

// Fills type (and count_type for lists) and name from "property [list <ct>] <t> <name>".
Status parse_property_words(const Words& w, std::size_t line_no, Property& p) {
  const bool list = w.size() >= 2 && w[1] == "list";
  if (w.size() != (list ? 5U : 3U)) {
    return header_error(
        ErrorCode::kParse, line_no,
        list ? "expected 'property list <count type> <item type> <name>'" : "expected 'property <type> <name>'");
  }
  const std::size_t type_at = list ? 3 : 1;
  const std::optional<ScalarType> type = scalar_type_named(w[type_at]);
  const std::optional<ScalarType> count_type = list ? scalar_type_named(w[2]) : type;
  if (!type || !count_type) {
    const std::string_view bad = type ? w[2] : w[type_at];
    return header_error(ErrorCode::kParse, line_no, "unknown property type '" + printable(bad) + "'");
  }
  if (list && is_float(*count_type)) {
    return header_error(ErrorCode::kParse, line_no,
                        "list count type '" + std::string(w[2]) + "' is not an integer type");
  }
  p.name = std::string(w.back());
  p.type = *type;
  p.is_list = list;
  p.count_type = *count_type;
  return {};
}

Status parse_property(const Words& w, std::size_t line_no, Header& h) {
  if (h.elements.empty()) return header_error(ErrorCode::kParse, line_no, "property before any element");
  Property p;
  Status st = parse_property_words(w, line_no, p);
  if (!st) return st;
  Element& el = h.elements.back();
  for (const Property& other : el.properties) {
    if (other.name == p.name) {
      return header_error(ErrorCode::kParse, line_no,
                          "element '" + printable(el.name) + "' already has a property '" + printable(p.name) + "'");
    }
  }
  el.properties.push_back(std::move(p));
  return {};
}

Status parse_header_line(const Words& w, std::size_t line_no, Header& h) {
  if (w[0] == "comment" || w[0] == "obj_info") return {};
  if (w[0] == "format") return parse_format(w, line_no, h);
  if (w[0] == "element") return parse_element(w, line_no, h);
  if (w[0] == "property") return parse_property(w, line_no, h);
  return header_error(ErrorCode::kParse, line_no, "unknown keyword '" + printable(w[0]) + "'");
}

Status assign_vertex_roles(Element& el) {
  constexpr std::array<std::string_view, 3> kAxes{"x", "y", "z"};
  constexpr std::array<Role, 3> kRoles{Role::kX, Role::kY, Role::kZ};
  for (std::size_t a = 0; a < 3; ++a) {
    Property* found = nullptr;
    for (Property& p : el.properties) found = p.name == kAxes[a] ? &p : found;
    const std::string what = "vertex property '" + std::string(kAxes[a]) + "'";
    if (found == nullptr)
      return make_error(ErrorCode::kParse, "ply: element vertex has no property '" + std::string(kAxes[a]) + "'");
    if (found->is_list) return make_error(ErrorCode::kParse, "ply: " + what + " is a list, expected a float or double");
    if (!is_float(found->type)) {
      return make_error(ErrorCode::kUnsupported, "ply: " + what + " has type " + type_name(found->type) +
                                                     "; only float and double coordinates are supported");
    }
    found->role = kRoles[a];
  }
  return {};
}

Status assign_face_roles(Element& el) {
  for (Property& p : el.properties) {
    if (p.name != "vertex_indices" && p.name != "vertex_index") continue;
    const std::string what = "ply: face property '" + p.name + "'";
    if (!p.is_list) return make_error(ErrorCode::kParse, what + " is not a list");
    if (is_float(p.type)) {
      return make_error(ErrorCode::kUnsupported,
                        what + " has index type " + type_name(p.type) + ", expected an integer type");
    }
    p.role = Role::kIndices;
    return {};  // any second index list is skipped
  }
  return make_error(ErrorCode::kParse, "ply: element face has no list property 'vertex_indices' or 'vertex_index'");
}

Status finish_header(Header& h) {
  if (!h.encoding) return make_error(ErrorCode::kParse, "ply: header has no format line");
  bool has_vertex = false;
  for (Element& el : h.elements) {
    Status st = el.kind == ElementKind::kVertex ? assign_vertex_roles(el)
                : el.kind == ElementKind::kFace ? assign_face_roles(el)
                                                : Status{};
    if (!st) return st;
    has_vertex = has_vertex || el.kind == ElementKind::kVertex;
  }
  if (!has_vertex) return make_error(ErrorCode::kParse, "ply: header has no 'element vertex'");
  return {};
}

bool starts_with_magic(std::string_view bytes) noexcept {
  if (bytes.substr(0, 3) != "ply") return false;
  return bytes.size() == 3 || bytes[3] == '\n' || bytes[3] == '\r';
}

Result<Header> parse_header(std::string_view bytes) {
  if (!starts_with_magic(bytes))
    return make_error(ErrorCode::kParse, "ply: not a PLY file (it does not start with 'ply')");
  const std::string_view window = bytes.substr(0, kPlyMaxHeaderBytes);
  Header h;
  std::size_t pos = 0;
  for (std::size_t line_no = 1;; ++line_no) {
    const std::size_t eol = window.find('\n', pos);
    if (eol == std::string_view::npos) {
      return make_error(ErrorCode::kParse,
                        window.size() < bytes.size()
                            ? "ply: missing end_header in the first " + std::to_string(window.size()) + " bytes"
                            : std::string("ply: missing end_header (the file ends inside the header)"));
    }
    const Words w = split_words(window.substr(pos, eol - pos));
    pos = eol + 1;
    if (line_no == 1 || w.empty()) continue;  // line 1 is the magic
    if (w[0] == "end_header") {
      if (w.size() != 1) return header_error(ErrorCode::kParse, line_no, "unexpected words after end_header");
      h.body_offset = pos;
      h.body_line = line_no + 1;
      Status st = finish_header(h);
      if (!st) return std::move(st).error();
      return h;
    }
    Status st = parse_header_line(w, line_no, h);
    if (!st) return std::move(st).error();
  }
}

// ---------------------------------------------------------------------------------------------
// Body size pre-check: refuse counts the body cannot hold before reserving anything.

std::uint64_t saturating_mul_add(std::uint64_t acc, std::uint64_t a, std::uint64_t b) noexcept {
  constexpr std::uint64_t kMax = std::numeric_limits<std::uint64_t>::max();
  if (b != 0 && a > kMax / b) return kMax;
  const std::uint64_t ab = a * b;
  return ab > kMax - acc ? kMax : acc + ab;
}

// Fewest bytes one instance can occupy. A face needs a count and at least three indices;
// an ASCII value needs at least one character plus a separator.
std::uint64_t min_row_bytes(const Element& el, Encoding enc) noexcept {
  std::uint64_t total = 0;
  for (const Property& p : el.properties) {
    const std::uint64_t items = p.role == Role::kIndices ? 3 : 0;
    if (enc == Encoding::kAscii) {
      total += 2 * (1 + items);
    } else {
      total += p.is_list ? scalar_size(p.count_type) + items * scalar_size(p.type) : scalar_size(p.type);
    }
  }
  return total;
}

Status check_body_size(const Header& h, std::size_t body_bytes) {
  std::uint64_t need = 0;
  for (const Element& el : h.elements) need = saturating_mul_add(need, el.count, min_row_bytes(el, *h.encoding));
  if (*h.encoding == Encoding::kAscii && need > 0) --need;  // the last line may lack its newline
  if (need <= body_bytes) return {};
  return make_error(ErrorCode::kParse, "ply: file ends too early: the header's element counts need at least " +
                                           std::to_string(need) + " bytes after end_header, but only " +
                                           std::to_string(body_bytes) + " follow");
}

// ---------------------------------------------------------------------------------------------
// Value sources. Both offer the same interface to the templated row readers below.

enum class Got : std::uint8_t { kOk, kEndOfData, kEndOfLine, kBadValue };

class BinarySource {
 public:
  BinarySource(std::string_view bytes, std::size_t offset) : data_(bytes), pos_(offset) {}

  bool begin_row() const noexcept { return true; }
  bool end_row() const noexcept { return true; }
  Got read_float(ScalarType t, double& out) {
    std::uint64_t bits = 0;
    const Got g = take(scalar_size(t), bits);
    out = decode_float(t, bits);
    return g;
  }
  Got read_int(ScalarType t, std::int64_t& out) {
    std::uint64_t bits = 0;
    const Got g = take(scalar_size(t), bits);
    out = decode_int(t, bits);
    return g;
  }
  Got skip(ScalarType t) { return skip_n(t, 1); }
  Got skip_n(ScalarType t, std::uint64_t n) {
    if (n > (data_.size() - pos_) / scalar_size(t)) return Got::kEndOfData;
    pos_ += static_cast<std::size_t>(n) * scalar_size(t);
    return Got::kOk;
  }
  bool has_trailing_data() const noexcept { return pos_ < data_.size(); }
  std::string where() const { return "byte " + std::to_string(pos_); }
  std::string_view last_token() const noexcept { return {}; }

 private:
  Got take(std::size_t n, std::uint64_t& bits) {
    if (data_.size() - pos_ < n) return Got::kEndOfData;
    bits = load_le(data_.data() + pos_, n);
    pos_ += n;
    return Got::kOk;
  }

  std::string_view data_;
  std::size_t pos_;
};

// One element instance per line, values separated by whitespace; blank lines are skipped.
class AsciiSource {
 public:
  AsciiSource(std::string_view body, std::size_t first_line) : text_(body), next_line_no_(first_line) {}

  bool begin_row() {
    while (pos_ < text_.size()) {
      std::size_t eol = text_.find('\n', pos_);
      if (eol == std::string_view::npos) eol = text_.size();
      line_ = text_.substr(pos_, eol - pos_);
      pos_ = eol < text_.size() ? eol + 1 : eol;
      line_no_ = next_line_no_++;
      if (next_token_peek()) return true;  // skips blank lines
    }
    line_ = {};
    return false;
  }
  bool end_row() { return !next_token_peek(); }
  Got read_float(ScalarType /*t*/, double& out) {
    const Got g = next_token();
    if (g != Got::kOk) return g;
    std::string_view tok = token_;
    if (tok.size() > 1 && tok[0] == '+' && tok[1] != '-') tok.remove_prefix(1);
    const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
    return ec == std::errc{} && end == tok.data() + tok.size() ? Got::kOk : Got::kBadValue;
  }
  Got read_int(ScalarType t, std::int64_t& out) {
    const Got g = next_token();
    if (g != Got::kOk) return g;
    std::string_view tok = token_;
    if (tok.size() > 1 && tok[0] == '+' && tok[1] != '-') tok.remove_prefix(1);
    const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
    const std::array<std::int64_t, 2> range = int_range(t);
    const bool ok = ec == std::errc{} && end == tok.data() + tok.size() && out >= range[0] && out <= range[1];
    return ok ? Got::kOk : Got::kBadValue;
  }
  Got skip(ScalarType t) {
    double d = 0;
    std::int64_t i = 0;
    return is_float(t) ? read_float(t, d) : read_int(t, i);
  }
  Got skip_n(ScalarType t, std::uint64_t n) {  // bounded by the tokens on the line
    for (std::uint64_t k = 0; k < n; ++k) {
      const Got g = skip(t);
      if (g != Got::kOk) return g;
    }
    return Got::kOk;
  }
  bool has_trailing_data() { return begin_row(); }
  std::string where() const { return "line " + std::to_string(line_no_); }
  std::string_view last_token() const noexcept { return token_; }

 private:
  // Drops leading whitespace of the line; true if a token remains.
  bool next_token_peek() {
    std::size_t i = 0;
    while (i < line_.size() && is_space(line_[i])) ++i;
    line_.remove_prefix(i);
    return !line_.empty();
  }
  Got next_token() {
    if (!next_token_peek()) return Got::kEndOfLine;
    std::size_t j = 0;
    while (j < line_.size() && !is_space(line_[j])) ++j;
    token_ = line_.substr(0, j);
    line_.remove_prefix(j);
    return Got::kOk;
  }

  std::string_view text_;
  std::size_t pos_ = 0;
  std::string_view line_;
  std::string_view token_;
  std::size_t line_no_ = 0;
  std::size_t next_line_no_;
};

// ---------------------------------------------------------------------------------------------
// Row readers, shared by both sources.

struct RowContext {
  const Element& el;
  std::uint64_t row;
  std::size_t num_vertices;
};

struct RowOut {
  Vec3 point = Vec3::Zero();
  std::vector<Face>* faces = nullptr;  // set while reading the face element
};

Error ends_error(const RowContext& ctx) {
  return make_error(ErrorCode::kParse, "ply: file ends after " + std::to_string(ctx.row) + " of " +
                                           std::to_string(ctx.el.count) + " " + plural(ctx.el));
}

template <class Src>
Error row_error(const Src& src, const RowContext& ctx, const std::string& what) {
  return make_error(ErrorCode::kParse, "ply: " + singular(ctx.el) + " " + std::to_string(ctx.row) + ": " + what + " (" +
                                           src.where() + ")");
}

template <class Src>
Error value_error(Got g, const Src& src, const RowContext& ctx, const Property& prop, ScalarType type) {
  if (g == Got::kEndOfData) return ends_error(ctx);
  if (g == Got::kEndOfLine) return row_error(src, ctx, "line ends inside property '" + printable(prop.name) + "'");
  return row_error(src, ctx,
                   "property '" + printable(prop.name) + "': '" + printable(src.last_token()) + "' is not a valid " +
                       type_name(type));
}

template <class Src>
Status read_coordinate(Src& src, const RowContext& ctx, const Property& prop, RowOut& out) {
  double v = 0;
  const Got g = src.read_float(prop.type, v);
  if (g != Got::kOk) return value_error(g, src, ctx, prop, prop.type);
  if (!std::isfinite(v)) return row_error(src, ctx, "coordinate '" + printable(prop.name) + "' is not finite");
  const int axis = prop.role == Role::kX ? 0 : prop.role == Role::kY ? 1 : 2;
  out.point(axis) = v;
  return {};
}

template <class Src>
Status check_index(const Src& src, const RowContext& ctx, std::int64_t v) {
  if (v < 0) return row_error(src, ctx, "references vertex " + std::to_string(v) + " (negative index)");
  if (static_cast<std::uint64_t>(v) >= ctx.num_vertices) {
    return row_error(src, ctx,
                     "references vertex " + std::to_string(v) + " but the file has " +
                         std::to_string(ctx.num_vertices) + " vertices");
  }
  return {};
}

Error too_many_triangles(const RowContext& ctx) {
  return make_error(ErrorCode::kOutOfRange, "ply: face " + std::to_string(ctx.row) + ": triangulating the polygons " +
                                                "gives more than the limit of " + std::to_string(kPlyMaxFaces) +
                                                " triangles");
}

// Reads one polygon and appends its fan triangulation; needs no buffer of the (untrusted) size.
template <class Src>
Status read_indices(Src& src, const RowContext& ctx, const Property& prop, RowOut& out) {
  std::int64_t n = 0;
  Got g = src.read_int(prop.count_type, n);
  if (g != Got::kOk) return value_error(g, src, ctx, prop, prop.count_type);
  if (n < 3)
    return row_error(
        src, ctx, "list '" + printable(prop.name) + "' has " + std::to_string(n) + " entries; a face needs at least 3");
  std::array<VertexId, 2> first_prev{};
  for (std::int64_t k = 0; k < n; ++k) {
    std::int64_t v = 0;
    g = src.read_int(prop.type, v);
    if (g != Got::kOk) return value_error(g, src, ctx, prop, prop.type);
    Status st = check_index(src, ctx, v);
    if (!st) return st;
    const auto id = static_cast<VertexId>(v);  // < num_vertices <= kPlyMaxVertices
    if (k >= 2 && out.faces->size() >= kPlyMaxFaces) return too_many_triangles(ctx);
    if (k >= 2) out.faces->push_back(Face{first_prev[0], first_prev[1], id});
    if (k == 0) first_prev[0] = id;
    first_prev[1] = id;
  }
  return {};
}

template <class Src>
Status skip_list(Src& src, const RowContext& ctx, const Property& prop) {
  std::int64_t n = 0;
  Got g = src.read_int(prop.count_type, n);
  if (g != Got::kOk) return value_error(g, src, ctx, prop, prop.count_type);
  if (n < 0)
    return row_error(src, ctx, "list '" + printable(prop.name) + "' has a negative count " + std::to_string(n));
  g = src.skip_n(prop.type, static_cast<std::uint64_t>(n));
  if (g != Got::kOk) return value_error(g, src, ctx, prop, prop.type);
  return {};
}

template <class Src>
Status read_property(Src& src, const RowContext& ctx, const Property& prop, RowOut& out) {
  switch (prop.role) {
    case Role::kX:
    case Role::kY:
    case Role::kZ:
      return read_coordinate(src, ctx, prop, out);
    case Role::kIndices:
      return read_indices(src, ctx, prop, out);
    case Role::kSkip:
      break;
  }
  if (prop.is_list) return skip_list(src, ctx, prop);
  const Got g = src.skip(prop.type);
  if (g != Got::kOk) return value_error(g, src, ctx, prop, prop.type);
  return {};
}

template <class Src>
Status read_row(Src& src, const RowContext& ctx, RowOut& out) {
  if (!src.begin_row()) return ends_error(ctx);
  for (const Property& prop : ctx.el.properties) {
    Status st = read_property(src, ctx, prop, out);
    if (!st) return st;
  }
  if (!src.end_row()) return row_error(src, ctx, "line has more values than the element's properties");
  return {};
}

template <class Src>
Status read_element(Src& src, const Element& el, std::size_t num_vertices, TriMesh& mesh) {
  if (el.properties.empty()) return {};  // such instances occupy no bytes and no lines
  RowOut out;
  // Reserving is safe: check_body_size() bounded el.count by the bytes present.
  if (el.kind == ElementKind::kVertex) mesh.vertices.reserve(static_cast<std::size_t>(el.count));
  if (el.kind == ElementKind::kFace) {
    mesh.faces.reserve(static_cast<std::size_t>(el.count));
    out.faces = &mesh.faces;
  }
  for (std::uint64_t row = 0; row < el.count; ++row) {
    Status st = read_row(src, RowContext{el, row, num_vertices}, out);
    if (!st) return st;
    if (el.kind == ElementKind::kVertex) mesh.vertices.push_back(out.point);
  }
  return {};
}

template <class Src>
Result<TriMesh> read_body(Src& src, const Header& h) {
  std::size_t num_vertices = 0;
  for (const Element& el : h.elements) {
    if (el.kind == ElementKind::kVertex) num_vertices = static_cast<std::size_t>(el.count);
  }
  TriMesh mesh;
  for (const Element& el : h.elements) {
    Status st = read_element(src, el, num_vertices, mesh);
    if (!st) return std::move(st).error();
  }
  if (src.has_trailing_data()) {
    return make_error(ErrorCode::kParse, "ply: unexpected data after the last element (" + src.where() +
                                             "); the header's counts do not match the body");
  }
  return mesh;
}

Result<TriMesh> parse_ply_impl(std::string_view bytes) {
  Result<Header> header = parse_header(bytes);
  if (!header) return std::move(header).error();
  Status st = check_body_size(*header, bytes.size() - header->body_offset);
  if (!st) return std::move(st).error();
  if (*header->encoding == Encoding::kAscii) {
    AsciiSource src(bytes.substr(header->body_offset), header->body_line);
    return read_body(src, *header);
  }
  BinarySource src(bytes, header->body_offset);
  return read_body(src, *header);
}

// ---------------------------------------------------------------------------------------------
// Writing

std::string ply_header(const TriMesh& mesh, PlyFormat format) {
  std::string h = "ply\nformat ";
  h += format == PlyFormat::kAscii ? "ascii" : "binary_little_endian";
  h += " 1.0\ncomment facemorph mesh, metres\nelement vertex " + std::to_string(mesh.vertices.size());
  h += "\nproperty double x\nproperty double y\nproperty double z\nelement face " + std::to_string(mesh.faces.size());
  h += "\nproperty list uchar int vertex_indices\nend_header\n";
  return h;
}

void append_text(std::string& out, double v) {
  std::array<char, 40> buf{};
  const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::general,
                                 std::numeric_limits<double>::max_digits10);
  out.append(buf.data(), res.ptr);
}

void append_ascii_body(std::string& out, const TriMesh& mesh) {
  for (const Vec3& p : mesh.vertices) {
    for (int a = 0; a < 3; ++a) {
      append_text(out, p(a));
      out.push_back(a < 2 ? ' ' : '\n');
    }
  }
  for (const Face& f : mesh.faces) {
    out += "3 " + std::to_string(f[0]) + ' ' + std::to_string(f[1]) + ' ' + std::to_string(f[2]) + '\n';
  }
}

void append_binary_body(std::string& out, const TriMesh& mesh) {
  out.reserve(out.size() + 24 * mesh.vertices.size() + 13 * mesh.faces.size());
  for (const Vec3& p : mesh.vertices) {
    for (int a = 0; a < 3; ++a) {
      const double v = p(a);
      std::uint64_t bits = 0;
      std::memcpy(&bits, &v, sizeof bits);
      append_le(out, bits, 8);
    }
  }
  for (const Face& f : mesh.faces) {
    out.push_back('\x03');
    for (const VertexId id : f) append_le(out, static_cast<std::uint32_t>(id), 4);
  }
}

Status validate_for_writing(const TriMesh& mesh) {
  if (mesh.vertices.size() > kPlyMaxVertices || mesh.faces.size() > kPlyMaxFaces) {
    return make_error(ErrorCode::kInvalidArgument, "ply: cannot write " + std::to_string(mesh.vertices.size()) +
                                                       " vertices and " + std::to_string(mesh.faces.size()) +
                                                       " faces: beyond the reader's limits");
  }
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (!mesh.vertices[i].allFinite()) {
      return make_error(ErrorCode::kInvalidArgument,
                        "ply: cannot write vertex " + std::to_string(i) + ": coordinate is not finite");
    }
  }
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (const VertexId id : mesh.faces[f]) {
      if (id < 0 || static_cast<std::size_t>(id) >= mesh.vertices.size()) {
        return make_error(ErrorCode::kInvalidArgument, "ply: cannot write face " + std::to_string(f) +
                                                           ": vertex index " + std::to_string(id) + " is out of range");
      }
    }
  }
  return {};
}

Error with_prefix(Error e, const std::string& prefix) {
  e.message.insert(0, prefix);
  return e;
}

// "ply: <what>" -> "ply: '<path>': <what>"
Error with_path(Error e, const std::filesystem::path& path) {
  constexpr std::string_view kPrefix = "ply: ";
  if (e.message.compare(0, kPrefix.size(), kPrefix) == 0) e.message.insert(kPrefix.size(), "'" + path.string() + "': ");
  return e;
}

Error exception_error(const std::exception& e) {
  const bool oom = dynamic_cast<const std::bad_alloc*>(&e) != nullptr;
  return make_error(oom ? ErrorCode::kOutOfRange : ErrorCode::kIo,
                    std::string("ply: ") + (oom ? "out of memory" : e.what()));
}

}  // namespace

Result<TriMesh> parse_ply(std::string_view bytes) {
  try {
    return parse_ply_impl(bytes);
  } catch (const std::exception& e) {
    return exception_error(e);
  }
}

Result<TriMesh> read_ply(const std::filesystem::path& path) {
  try {
    Result<std::string> bytes = read_file_limited(path, kPlyMaxFileBytes);
    if (!bytes) return with_prefix(std::move(bytes).error(), "ply: ");
    Result<TriMesh> mesh = parse_ply_impl(*bytes);
    if (!mesh) return with_path(std::move(mesh).error(), path);
    return mesh;
  } catch (const std::exception& e) {
    return exception_error(e);
  }
}

std::string ply_to_bytes(const TriMesh& mesh, PlyFormat format) {
  std::string out = ply_header(mesh, format);
  if (format == PlyFormat::kAscii) {
    append_ascii_body(out, mesh);
  } else {
    append_binary_body(out, mesh);
  }
  return out;
}

Status write_ply(const std::filesystem::path& path, const TriMesh& mesh, PlyFormat format) {
  try {
    Status valid = validate_for_writing(mesh);
    if (!valid) return valid;
    Status st = write_file_atomic(path, ply_to_bytes(mesh, format));
    if (!st) return with_prefix(std::move(st).error(), "ply: ");
    return {};
  } catch (const std::exception& e) {
    return exception_error(e);
  }
}

}  // namespace fm
