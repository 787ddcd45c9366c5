// The daemon's socket protocol (daemon/protocol.h): a client's bytes framed into lines as
// Service::on_client and handle_line frame them ('\n' ends a request, a '\r' before it is
// dropped, empty lines are skipped, an unfinished line beyond kMaxLineBytes is refused), each
// line through parse_request() and the reply the daemon would send through parse_message(),
// as facemorphctl reads it. Each line is also read as a message from the daemon.
#include <string>

#include "daemon/protocol.h"
#include "tests/fuzz/fuzz_target.h"

namespace fm::fuzz_protocol {
namespace {

using proto::Code;

void check_reply(const std::string& reply, bool ok, const nlohmann::json& id) {
  FM_FUZZ_CHECK(!reply.empty() && reply.back() == '\n' && reply.find('\n') == reply.size() - 1);
  const Result<proto::Message> m = proto::parse_message(std::string_view(reply).substr(0, reply.size() - 1));
  FM_FUZZ_CHECK(m.ok());
  FM_FUZZ_CHECK(!m->is_event && m->ok == ok && m->id == id);
}

void handle_line(std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (line.empty()) return;
  if (const Result<proto::Message> m = proto::parse_message(line); !m) FM_FUZZ_CHECK(fuzz::one_line(m.error().message));
  auto parsed = proto::parse_request(line);
  if (const auto* err = std::get_if<proto::ProtocolError>(&parsed)) {
    FM_FUZZ_CHECK(fuzz::one_line(err->message));
    FM_FUZZ_CHECK(err->id.is_null() || err->id.is_string() || err->id.is_number_integer());
    check_reply(proto::error_reply(err->id, err->code, err->message), false, err->id);
    return;
  }
  const proto::Request& r = std::get<proto::Request>(parsed);
  FM_FUZZ_CHECK(std::string_view(proto::op_name(r.op)) != "?");
  if (r.name) FM_FUZZ_CHECK(!r.name->empty() && r.name->size() <= 64);
  if (r.sex) FM_FUZZ_CHECK(*r.sex == "f" || *r.sex == "m");
  if (r.user) {
    if (const auto* uid = std::get_if<std::int64_t>(&*r.user)) FM_FUZZ_CHECK(*uid >= 1);
  }
  // The daemon echoes the request's id and its strings (names) in its replies.
  nlohmann::ordered_json result = {{"op", proto::op_name(r.op)}};
  if (r.name) result["name"] = *r.name;
  if (r.kind) result["kind"] = *r.kind;
  check_reply(proto::ok_reply(r.id, result), true, r.id);
}

}  // namespace
}  // namespace fm::fuzz_protocol

FM_FUZZ_TARGET(protocol) {
  const std::string_view in = fm::fuzz::as_text(data, size);
  std::size_t start = 0;
  for (;;) {
    const std::size_t nl = in.find('\n', start);
    if (nl == std::string_view::npos) break;
    fm::fuzz_protocol::handle_line(in.substr(start, nl - start));
    start = nl + 1;
  }
  if (in.size() - start > fm::proto::kMaxLineBytes) {
    const std::string reply = fm::proto::error_reply(nullptr, fm::proto::Code::kTooLarge, "request too long; closing");
    fm::fuzz_protocol::check_reply(reply, false, nullptr);
  }
  return 0;
}
