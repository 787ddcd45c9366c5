#include "storage/files/landmarks_json.h"

#include <array>
#include <charconv>
#include <cmath>
#include <exception>
#include <limits>
#include <new>
#include <nlohmann/json.hpp>

#include "storage/files/atomic_write.h"

namespace fm {
namespace {

using nlohmann::json;

struct Key {
  std::string_view name;
  Vec3 FaceLandmarks::*member;
};

constexpr std::array<Key, 4> kKeys{{
    {"left_eye", &FaceLandmarks::left_eye},
    {"right_eye", &FaceLandmarks::right_eye},
    {"nose_tip", &FaceLandmarks::nose_tip},
    {"chin", &FaceLandmarks::chin},
}};

Error parse_error(const std::string& what) { return make_error(ErrorCode::kParse, "landmarks: " + what); }

// Untrusted or library text in a one-line message: control bytes become '?'.
std::string one_line(std::string text) {
  for (char& c : text) {
    if (static_cast<unsigned char>(c) < 0x20) c = '?';
  }
  return text;
}

Result<Vec3> parse_point(const json& root, std::string_view name) {
  const std::string key(name);
  const auto it = root.find(key);
  if (it == root.end()) return parse_error("missing key '" + key + "'");
  if (!it->is_array()) return parse_error("'" + key + "' is not an array [x, y, z]");
  if (it->size() != 3) {
    return parse_error("'" + key + "' has " + std::to_string(it->size()) + " elements, expected 3 [x, y, z]");
  }
  Vec3 p;
  for (std::size_t i = 0; i < 3; ++i) {
    const json& v = (*it)[i];
    const std::string where = "'" + key + "'[" + std::to_string(i) + "]";
    if (!v.is_number()) return parse_error(where + " is not a number");
    p(static_cast<Eigen::Index>(i)) = v.get<double>();
    if (!std::isfinite(p(static_cast<Eigen::Index>(i)))) return parse_error(where + " is not finite");
  }
  return p;
}

// Parses the text; remembers the last top-level key seen, to name it if a number overflows.
Result<json> parse_tree(std::string_view text) {
  std::string last_key;
  const json::parser_callback_t note_key = [&last_key](int depth, json::parse_event_t event, json& parsed) {
    if (depth == 1 && event == json::parse_event_t::key && parsed.is_string()) last_key = parsed.get<std::string>();
    return true;
  };
  try {
    return json::parse(text.begin(), text.end(), note_key);
  } catch (const json::out_of_range& e) {  // 406: a number such as 1e999 does not fit a double
    const std::string where = last_key.empty() ? std::string() : "'" + one_line(last_key.substr(0, 64)) + "': ";
    return parse_error(where + "number is not finite (" + one_line(e.what()) + ")");
  } catch (const json::exception& e) {
    return parse_error("invalid JSON: " + one_line(e.what()));
  }
}

Result<FaceLandmarks> parse_impl(std::string_view text) {
  Result<json> root = parse_tree(text);
  if (!root) return std::move(root).error();
  if (!root->is_object()) return parse_error("top level is not a JSON object");
  FaceLandmarks out;
  for (const Key& k : kKeys) {
    Result<Vec3> p = parse_point(*root, k.name);
    if (!p) return std::move(p).error();
    out.*k.member = *p;
  }
  return out;
}

void append_number(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  if (v == 0 && std::signbit(v)) {
    out += "-0.0";  // JSON readers take "-0" for the integer 0 and drop the sign
    return;
  }
  std::array<char, 40> buf{};
  const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::general,
                                 std::numeric_limits<double>::max_digits10);
  out.append(buf.data(), res.ptr);
}

Error exception_error(const std::exception& e) {
  const bool oom = dynamic_cast<const std::bad_alloc*>(&e) != nullptr;
  return make_error(oom ? ErrorCode::kOutOfRange : ErrorCode::kIo,
                    std::string("landmarks: ") + (oom ? "out of memory" : e.what()));
}

constexpr std::string_view kPrefix = "landmarks: ";

Error with_prefix(Error e) {
  e.message.insert(0, kPrefix);
  return e;
}

// "landmarks: <what>" -> "landmarks: '<path>': <what>"
Error with_path(Error e, const std::filesystem::path& path) {
  if (e.message.compare(0, kPrefix.size(), kPrefix) != 0) return e;
  std::string quoted(1, '\'');  // not "'" + string&&: g++ 12 -O2 gives a false -Wrestrict (PR 105651)
  quoted.append(path.string()).append("': ");
  e.message.insert(kPrefix.size(), quoted);
  return e;
}

}  // namespace

Result<FaceLandmarks> parse_landmarks_json(std::string_view text) {
  try {
    return parse_impl(text);
  } catch (const std::exception& e) {  // bad_alloc, or a json accessor we did not expect to throw
    return exception_error(e);
  }
}

Result<FaceLandmarks> read_landmarks_json(const std::filesystem::path& path) {
  try {
    Result<std::string> text = read_file_limited(path, kLandmarksMaxFileBytes);
    if (!text) return with_prefix(std::move(text).error());
    Result<FaceLandmarks> out = parse_impl(*text);
    if (!out) return with_path(std::move(out).error(), path);
    return out;
  } catch (const std::exception& e) {
    return exception_error(e);
  }
}

std::string landmarks_to_json(const FaceLandmarks& landmarks) {
  std::string out = "{\n";
  for (std::size_t i = 0; i < kKeys.size(); ++i) {
    const Vec3& p = landmarks.*kKeys[i].member;
    out += "  \"" + std::string(kKeys[i].name) + "\": [";
    for (Eigen::Index a = 0; a < 3; ++a) {
      append_number(out, p(a));
      out += a < 2 ? ", " : "]";
    }
    out += i + 1 < kKeys.size() ? ",\n" : "\n";
  }
  out += "}\n";
  return out;
}

Status write_landmarks_json(const std::filesystem::path& path, const FaceLandmarks& landmarks) {
  try {
    for (const Key& k : kKeys) {
      if (!(landmarks.*k.member).allFinite()) {
        return make_error(ErrorCode::kInvalidArgument,
                          "landmarks: cannot write '" + std::string(k.name) + "': coordinate is not finite");
      }
    }
    Status st = write_file_atomic(path, landmarks_to_json(landmarks));
    if (!st) return with_prefix(std::move(st).error());
    return {};
  } catch (const std::exception& e) {
    return exception_error(e);
  }
}

}  // namespace fm
