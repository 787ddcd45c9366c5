// The facemorphd socket protocol, version 1 (STYLE G16), parsed and written in one place for the
// daemon and its client (facemorphctl).
//
// Transport: a Unix stream socket; each message is one line of JSON (UTF-8) ended by '\n'.
//   request:  {"v":1, "id":<any JSON scalar>, "op":"<name>", ...params}
//   reply:    {"v":1, "id":<same>, "ok":true, ...result}
//             {"v":1, "id":<same or null>, "ok":false, "error":{"code":"<code>", "message":"<one line>"}}
//   event:    {"v":1, "event":"<state|scan>", ...}     (only after a "subscribe" request)
// A line longer than kMaxLineBytes is refused ("too_large") and the connection closed, as the
// rest of the line cannot be told from the next request.
//
// parse_request() checks the envelope and every parameter's type and range for its op, so the
// handlers never see bytes or unchecked JSON. Nothing here throws: nlohmann's exceptions are
// caught inside and become errors.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

#include <nlohmann/json.hpp>

#include "algo/core/result.h"

namespace fm::proto {

inline constexpr int kVersion = 1;
inline constexpr std::size_t kMaxLineBytes = 64 * 1024;  // a request line, '\n' excluded

enum class Op : std::uint8_t {
  kStatus,
  kUserAdd,
  kUserList,
  kUserGet,
  kUserDelete,
  kScanStart,
  kScanCancel,
  kScanGet,
  kHistory,
  kReferenceAdd,
  kBackup,
  kSubscribe,
};
const char* op_name(Op op) noexcept;

// Error codes of replies (the "code" string; stable, scripts rely on them).
enum class Code : std::uint8_t {
  kBadRequest,          // not JSON, not an object, missing/ill-typed envelope or parameter
  kTooLarge,            // line over kMaxLineBytes
  kUnsupportedVersion,  // "v" is not 1
  kUnknownOp,
  kForbidden,           // the peer may not do this
  kNotFound,            // no such user / scan
  kConflict,            // a user of that name exists
  kBusy,                // a scan is in progress, or too many clients
  kNoSensor,            // the sensor is absent or lost
  kStorage,             // the database or the state directory failed
  kInternal,
};
const char* code_name(Code c) noexcept;

// A user named by id (a JSON integer) or display name (a JSON string).
using UserRef = std::variant<std::int64_t, std::string>;

struct Request {
  nlohmann::json id;  // echoed; null when absent
  Op op = Op::kStatus;
  std::optional<UserRef> user;            // user.get/delete, scan.start, history, reference.add
  std::optional<std::string> name;        // user.add (1..64 bytes)
  std::optional<std::string> sex;         // user.add: "f" | "m"
  std::optional<std::int64_t> birth_year; // user.add
  std::optional<double> height_m;         // user.add
  std::optional<std::int64_t> owner_uid;  // user.add (admins only)
  std::optional<std::int64_t> scan;       // scan.get: the scan id
  std::optional<std::int64_t> from_ms, to_ms;  // history: unix ms, inclusive
  bool attempts = false;                  // history: every attempt, not only stored scans
  std::optional<std::string> kind, unit;  // reference.add
  std::optional<double> value;            // reference.add
  std::optional<std::int64_t> time_ms;    // reference.add (default: now)
};

struct ProtocolError {
  Code code;
  std::string message;
  nlohmann::json id;  // the request's id when it could be read, else null
};

// One request line (without its '\n'). Never throws.
std::variant<Request, ProtocolError> parse_request(std::string_view line);

// Reply lines, '\n' included. `result` must be an object; its members follow "ok" and may not
// be named v, id, ok or error (FM_ASSERT: a bug).
std::string ok_reply(const nlohmann::json& id, const nlohmann::ordered_json& result);
std::string error_reply(const nlohmann::json& id, Code code, std::string_view message);
std::string event_line(std::string_view event, const nlohmann::ordered_json& body);

// Client side: a request line ('\n' included) and a parsed reply or event.
std::string request_line(const nlohmann::json& id, Op op, const nlohmann::json& params);
struct Message {
  bool is_event = false;
  std::string event;         // for events
  nlohmann::json id;         // for replies
  bool ok = false;
  std::string error_code, error_message;
  nlohmann::json body;       // the whole object
};
Result<Message> parse_message(std::string_view line);

}  // namespace fm::proto
