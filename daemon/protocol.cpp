#include "daemon/protocol.h"

#include "algo/core/assert.h"

#include <array>
#include <cmath>
#include <limits>

namespace fm::proto {
namespace {

using json = nlohmann::json;

struct OpInfo {
  Op op;
  const char* name;
  const char* params;  // allowed parameter names, space-separated; a leading '!' marks a required one
};

constexpr std::array<OpInfo, 12> kOps{{
    {Op::kStatus, "status", ""},
    {Op::kUserAdd, "user.add", "!name sex birth_year height_m owner_uid"},
    {Op::kUserList, "user.list", ""},
    {Op::kUserGet, "user.get", "!user"},
    {Op::kUserDelete, "user.delete", "!user"},
    {Op::kScanStart, "scan.start", "!user"},
    {Op::kScanCancel, "scan.cancel", ""},
    {Op::kScanGet, "scan.get", "!scan"},
    {Op::kHistory, "history", "!user from_ms to_ms attempts"},
    {Op::kReferenceAdd, "reference.add", "!user !kind !value !unit time_ms"},
    {Op::kBackup, "backup", ""},
    {Op::kSubscribe, "subscribe", ""},
}};

// A client's text quoted in an error message: at most 64 bytes, control characters (a "\n"
// escaped in the JSON string, ESC) as '?', so that the message stays one line.
std::string quoted_text(std::string_view text) {
  std::string out(text.substr(0, 64));
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  }
  return "'" + out + "'";
}

// The envelope's own members, allowed with every op.
bool is_envelope(std::string_view k) { return k == "v" || k == "id" || k == "op"; }

// Whether `key` is in the op's list; sets `required`.
bool allowed(const OpInfo& info, std::string_view key, bool& required) {
  std::string_view p(info.params);
  while (!p.empty()) {
    const std::size_t sp = p.find(' ');
    std::string_view tok = p.substr(0, sp);
    p = sp == std::string_view::npos ? std::string_view() : p.substr(sp + 1);
    const bool req = !tok.empty() && tok[0] == '!';
    if (req) tok.remove_prefix(1);
    if (tok == key) {
      required = req;
      return true;
    }
  }
  return false;
}

struct Fail {
  Code code;
  std::string message;
};

std::optional<Fail> get_int(const json& o, const char* key, std::int64_t lo, std::int64_t hi, std::optional<std::int64_t>& out) {
  const auto it = o.find(key);
  if (it == o.end()) return std::nullopt;
  if (!it->is_number_integer()) return Fail{Code::kBadRequest, std::string("'") + key + "' must be an integer"};
  const std::int64_t v = it->is_number_unsigned() && it->get<std::uint64_t>() > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())
                             ? std::numeric_limits<std::int64_t>::max()
                             : it->get<std::int64_t>();
  if (v < lo || v > hi) {
    return Fail{Code::kBadRequest, std::string("'") + key + "' must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]"};
  }
  out = v;
  return std::nullopt;
}

std::optional<Fail> get_number(const json& o, const char* key, double lo, double hi, std::optional<double>& out) {
  const auto it = o.find(key);
  if (it == o.end()) return std::nullopt;
  if (!it->is_number()) return Fail{Code::kBadRequest, std::string("'") + key + "' must be a number"};
  const double v = it->get<double>();
  if (!std::isfinite(v) || v < lo || v > hi) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "'%s' must be a number in [%g, %g]", key, lo, hi);
    return Fail{Code::kBadRequest, buf};
  }
  out = v;
  return std::nullopt;
}

std::optional<Fail> get_string(const json& o, const char* key, std::size_t max_bytes, std::optional<std::string>& out) {
  const auto it = o.find(key);
  if (it == o.end()) return std::nullopt;
  if (!it->is_string()) return Fail{Code::kBadRequest, std::string("'") + key + "' must be a string"};
  std::string s = it->get<std::string>();
  if (s.empty() || s.size() > max_bytes) {
    return Fail{Code::kBadRequest, std::string("'") + key + "' must have 1.." + std::to_string(max_bytes) + " bytes"};
  }
  for (const unsigned char c : s) {
    if (c < 0x20 || c == 0x7f) return Fail{Code::kBadRequest, std::string("'") + key + "' holds a control character"};
  }
  out = std::move(s);
  return std::nullopt;
}

constexpr std::int64_t kMaxMs = 253402300799999;  // 9999-12-31

std::optional<Fail> read_params(const json& o, Request& r) {
  if (const auto it = o.find("user"); it != o.end()) {
    if (it->is_number_integer()) {
      std::optional<std::int64_t> id;
      if (auto f = get_int(o, "user", 1, std::numeric_limits<std::int64_t>::max(), id)) return f;
      r.user = *id;
    } else if (it->is_string()) {
      std::optional<std::string> name;
      if (auto f = get_string(o, "user", 64, name)) return f;
      r.user = std::move(*name);
    } else {
      return Fail{Code::kBadRequest, "'user' must be a user id (integer) or a display name (string)"};
    }
  }
  if (auto f = get_string(o, "name", 64, r.name)) return f;
  if (auto f = get_string(o, "sex", 1, r.sex)) return f;
  if (r.sex && *r.sex != "f" && *r.sex != "m") return Fail{Code::kBadRequest, "'sex' must be \"f\" or \"m\""};
  if (auto f = get_int(o, "birth_year", 1900, 2100, r.birth_year)) return f;
  if (auto f = get_number(o, "height_m", 0.5, 2.5, r.height_m)) return f;
  if (auto f = get_int(o, "owner_uid", 0, 4294967294, r.owner_uid)) return f;
  if (auto f = get_int(o, "scan", 1, std::numeric_limits<std::int64_t>::max(), r.scan)) return f;
  if (auto f = get_int(o, "from_ms", 0, kMaxMs, r.from_ms)) return f;
  if (auto f = get_int(o, "to_ms", 0, kMaxMs, r.to_ms)) return f;
  if (auto f = get_int(o, "time_ms", 0, kMaxMs, r.time_ms)) return f;
  if (const auto it = o.find("attempts"); it != o.end()) {
    if (!it->is_boolean()) return Fail{Code::kBadRequest, "'attempts' must be true or false"};
    r.attempts = it->get<bool>();
  }
  if (auto f = get_string(o, "kind", 16, r.kind)) return f;
  if (auto f = get_string(o, "unit", 8, r.unit)) return f;
  if (auto f = get_number(o, "value", -1e9, 1e9, r.value)) return f;
  return std::nullopt;
}

std::variant<Request, ProtocolError> parse_object(const json& o) {
  json id = nullptr;
  if (const auto it = o.find("id"); it != o.end()) {
    if (!(it->is_null() || it->is_string() || it->is_number_integer())) {
      return ProtocolError{Code::kBadRequest, "'id' must be a string, an integer or null", nullptr};
    }
    if (it->is_string() && it->get_ref<const std::string&>().size() > 128) {
      return ProtocolError{Code::kBadRequest, "'id' is longer than 128 bytes", nullptr};
    }
    id = *it;
  }
  const auto v = o.find("v");
  if (v == o.end()) return ProtocolError{Code::kBadRequest, "missing 'v' (protocol version)", id};
  if (!v->is_number_integer() || v->get<std::int64_t>() != kVersion) {
    return ProtocolError{Code::kUnsupportedVersion, "protocol version must be 1", id};
  }
  const auto op = o.find("op");
  if (op == o.end() || !op->is_string()) return ProtocolError{Code::kBadRequest, "missing 'op' (a string)", id};
  const std::string& name = op->get_ref<const std::string&>();
  const OpInfo* info = nullptr;
  for (const OpInfo& i : kOps) {
    if (name == i.name) info = &i;
  }
  if (info == nullptr) {
    return ProtocolError{Code::kUnknownOp, "unknown op " + quoted_text(name), id};
  }
  for (auto it = o.begin(); it != o.end(); ++it) {
    bool required = false;
    if (!is_envelope(it.key()) && !allowed(*info, it.key(), required)) {
      return ProtocolError{Code::kBadRequest, "unknown parameter " + quoted_text(it.key()) + " for " + info->name, id};
    }
  }
  // Required parameters.
  std::string_view p(info->params);
  while (!p.empty()) {
    const std::size_t sp = p.find(' ');
    const std::string_view tok = p.substr(0, sp);
    p = sp == std::string_view::npos ? std::string_view() : p.substr(sp + 1);
    if (!tok.empty() && tok[0] == '!' && !o.contains(std::string(tok.substr(1)))) {
      return ProtocolError{Code::kBadRequest, std::string(info->name) + " needs '" + std::string(tok.substr(1)) + "'", id};
    }
  }
  Request r;
  r.id = id;
  r.op = info->op;
  if (auto f = read_params(o, r)) return ProtocolError{f->code, std::move(f->message), id};
  return r;
}

}  // namespace

const char* op_name(Op op) noexcept {
  for (const OpInfo& i : kOps) {
    if (i.op == op) return i.name;
  }
  return "?";
}

const char* code_name(Code c) noexcept {
  switch (c) {
    case Code::kBadRequest: return "bad_request";
    case Code::kTooLarge: return "too_large";
    case Code::kUnsupportedVersion: return "unsupported_version";
    case Code::kUnknownOp: return "unknown_op";
    case Code::kForbidden: return "forbidden";
    case Code::kNotFound: return "not_found";
    case Code::kConflict: return "conflict";
    case Code::kBusy: return "busy";
    case Code::kNoSensor: return "no_sensor";
    case Code::kStorage: return "storage";
    case Code::kInternal: return "internal";
  }
  return "internal";
}

std::variant<Request, ProtocolError> parse_request(std::string_view line) {
  if (line.size() > kMaxLineBytes) {
    return ProtocolError{Code::kTooLarge, "request longer than " + std::to_string(kMaxLineBytes) + " bytes", nullptr};
  }
  // allow_exceptions = false: a parse error gives a "discarded" value instead of throwing.
  const json o = json::parse(line.begin(), line.end(), nullptr, false);
  if (o.is_discarded()) return ProtocolError{Code::kBadRequest, "malformed JSON", nullptr};
  if (!o.is_object()) return ProtocolError{Code::kBadRequest, "a request must be a JSON object", nullptr};
  try {
    return parse_object(o);
  } catch (const std::exception& e) {  // nlohmann type errors: not expected after the checks above
    return ProtocolError{Code::kBadRequest, std::string("malformed request: ") + e.what(), nullptr};
  }
}

namespace {

std::string dump_line(const nlohmann::ordered_json& j) {
  // error_handler replace: invalid UTF-8 in a string (a display name from the database) is
  // written as U+FFFD instead of throwing.
  std::string s = j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
  s.push_back('\n');
  return s;
}

}  // namespace

std::string ok_reply(const nlohmann::json& id, const nlohmann::ordered_json& result) {
  nlohmann::ordered_json j;
  j["v"] = kVersion;
  j["id"] = id;
  j["ok"] = true;
  if (result.is_object()) {
    for (auto it = result.begin(); it != result.end(); ++it) {
      FM_ASSERT(it.key() != "v" && it.key() != "id" && it.key() != "ok" && it.key() != "error",
                "a reply's result must not use the envelope's keys");
      j[it.key()] = it.value();
    }
  }
  return dump_line(j);
}

std::string error_reply(const nlohmann::json& id, Code code, std::string_view message) {
  nlohmann::ordered_json j;
  j["v"] = kVersion;
  j["id"] = id;
  j["ok"] = false;
  j["error"] = {{"code", code_name(code)}, {"message", std::string(message)}};
  return dump_line(j);
}

std::string event_line(std::string_view event, const nlohmann::ordered_json& body) {
  nlohmann::ordered_json j;
  j["v"] = kVersion;
  j["event"] = std::string(event);
  if (body.is_object()) {
    for (auto it = body.begin(); it != body.end(); ++it) j[it.key()] = it.value();
  }
  return dump_line(j);
}

std::string request_line(const nlohmann::json& id, Op op, const nlohmann::json& params) {
  nlohmann::ordered_json j;
  j["v"] = kVersion;
  j["id"] = id;
  j["op"] = op_name(op);
  if (params.is_object()) {
    for (auto it = params.begin(); it != params.end(); ++it) j[it.key()] = it.value();
  }
  return dump_line(j);
}

namespace {
Result<Message> parse_message_object(std::string_view line);
}  // namespace

Result<Message> parse_message(std::string_view line) {
  try {
    return parse_message_object(line);
  } catch (const std::exception& e) {  // an ill-typed member (nlohmann type_error)
    return make_error(ErrorCode::kParse, std::string("the daemon sent a malformed message: ") + e.what());
  }
}

namespace {
Result<Message> parse_message_object(std::string_view line) {
  const json o = json::parse(line.begin(), line.end(), nullptr, false);
  if (o.is_discarded() || !o.is_object()) return make_error(ErrorCode::kParse, "the daemon sent a line that is not a JSON object");
  Message m;
  const auto v = o.find("v");
  if (v == o.end() || !v->is_number_integer() || v->get<std::int64_t>() != kVersion) {
    return make_error(ErrorCode::kUnsupported, "the daemon speaks another protocol version");
  }
  if (const auto e = o.find("event"); e != o.end() && e->is_string()) {
    m.is_event = true;
    m.event = e->get<std::string>();
  } else {
    const auto ok = o.find("ok");
    if (ok == o.end() || !ok->is_boolean()) return make_error(ErrorCode::kParse, "a reply without 'ok'");
    m.ok = ok->get<bool>();
    if (const auto id = o.find("id"); id != o.end()) m.id = *id;
    if (!m.ok) {
      const auto err = o.find("error");
      if (err == o.end() || !err->is_object()) return make_error(ErrorCode::kParse, "an error reply without 'error'");
      m.error_code = err->value("code", std::string("internal"));
      m.error_message = err->value("message", std::string());
    }
  }
  m.body = o;
  return m;
}
}  // namespace

}  // namespace fm::proto
