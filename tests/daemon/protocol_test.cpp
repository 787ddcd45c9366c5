// The socket protocol's parser and writer (daemon/protocol.h): every malformed request gets a
// typed error with the request's id when it can be read; nothing throws.
#include "daemon/protocol.h"

#include <string>

#include <gtest/gtest.h>

namespace fm::proto {
namespace {

using json = nlohmann::json;

Request ok(std::string_view line) {
  auto r = parse_request(line);
  if (auto* e = std::get_if<ProtocolError>(&r)) ADD_FAILURE() << line << ": " << e->message;
  return std::holds_alternative<Request>(r) ? std::get<Request>(r) : Request{};
}

ProtocolError bad(std::string_view line) {
  auto r = parse_request(line);
  if (std::holds_alternative<Request>(r)) {
    ADD_FAILURE() << line << ": accepted";
    return {Code::kInternal, "", nullptr};
  }
  return std::get<ProtocolError>(r);
}

TEST(Protocol, ParsesEveryOpWithItsParameters) {
  EXPECT_EQ(ok(R"({"v":1,"id":7,"op":"status"})").op, Op::kStatus);
  const Request a = ok(R"({"v":1,"id":"a","op":"user.add","name":"Ann","sex":"f","birth_year":1980,"height_m":1.62})");
  EXPECT_EQ(a.op, Op::kUserAdd);
  EXPECT_EQ(a.id, json("a"));
  EXPECT_EQ(*a.name, "Ann");
  EXPECT_EQ(*a.sex, "f");
  EXPECT_EQ(*a.birth_year, 1980);
  EXPECT_DOUBLE_EQ(*a.height_m, 1.62);
  const Request byid = ok(R"({"v":1,"op":"scan.start","user":12})");
  EXPECT_EQ(std::get<std::int64_t>(*byid.user), 12);
  EXPECT_TRUE(byid.id.is_null());
  const Request byname = ok(R"({"v":1,"op":"history","user":"Ann","from_ms":0,"to_ms":5,"attempts":true})");
  EXPECT_EQ(std::get<std::string>(*byname.user), "Ann");
  EXPECT_EQ(*byname.to_ms, 5);
  EXPECT_TRUE(byname.attempts);
  const Request ref = ok(R"({"v":1,"op":"reference.add","user":1,"kind":"weight","value":71.5,"unit":"kg"})");
  EXPECT_DOUBLE_EQ(*ref.value, 71.5);
  for (const char* op : {"user.list", "scan.cancel", "backup", "subscribe"}) {
    EXPECT_EQ(op_name(ok(std::string(R"({"v":1,"op":")") + op + "\"}").op), std::string(op));
  }
  EXPECT_EQ(*ok(R"({"v":1,"op":"scan.get","scan":3})").scan, 3);
}

TEST(Protocol, RefusesMalformedRequestsWithTheRightCode) {
  EXPECT_EQ(bad("").code, Code::kBadRequest);
  EXPECT_EQ(bad("{\"v\":1,").code, Code::kBadRequest);
  EXPECT_EQ(bad("[1,2]").code, Code::kBadRequest);
  EXPECT_EQ(bad("\"status\"").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"id":1,"op":"status"})").code, Code::kBadRequest);     // no version
  EXPECT_EQ(bad(R"({"v":2,"id":1,"op":"status"})").code, Code::kUnsupportedVersion);
  EXPECT_EQ(bad(R"({"v":"1","op":"status"})").code, Code::kUnsupportedVersion);
  EXPECT_EQ(bad(R"({"v":1,"id":1})").code, Code::kBadRequest);             // no op
  EXPECT_EQ(bad(R"({"v":1,"op":3})").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"reboot"})").code, Code::kUnknownOp);
  EXPECT_EQ(bad(R"({"v":1,"op":"status","verbose":true})").code, Code::kBadRequest);  // unknown parameter
  EXPECT_EQ(bad(R"({"v":1,"op":"user.get"})").code, Code::kBadRequest);              // required missing
  EXPECT_EQ(bad(R"({"v":1,"op":"user.get","user":1.5})").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"user.get","user":0})").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"user.get","user":[1]})").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"user.add","name":""})").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"user.add","name":"a\u0007b"})").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"user.add","name":")" + std::string(65, 'x') + "\"}").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"user.add","name":"A","sex":"x"})").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"user.add","name":"A","birth_year":1800})").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"user.add","name":"A","height_m":"tall"})").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"history","user":1,"attempts":1})").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"history","user":1,"from_ms":-1})").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"history","user":1,"to_ms":18446744073709551615})").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"reference.add","user":1,"kind":"weight","value":1e400,"unit":"kg"})").code, Code::kBadRequest);
  EXPECT_EQ(bad(R"({"v":1,"op":"status","id":{"a":1}})").code, Code::kBadRequest);
  EXPECT_EQ(bad(std::string(kMaxLineBytes + 1, ' ')).code, Code::kTooLarge);
}

TEST(Protocol, AnErrorCarriesTheIdWhenItCouldBeRead) {
  EXPECT_EQ(bad(R"({"v":1,"id":42,"op":"nope"})").id, json(42));
  EXPECT_EQ(bad(R"({"v":9,"id":"x","op":"status"})").id, json("x"));
  EXPECT_TRUE(bad("not json").id.is_null());
}

TEST(Protocol, RepliesAndEventsAreOneLineOfJsonThatTheClientReads) {
  const std::string r = ok_reply(5, nlohmann::ordered_json{{"id2", 1}, {"name", "Zoë"}});
  ASSERT_EQ(r.back(), '\n');
  EXPECT_EQ(r.find('\n'), r.size() - 1);
  auto m = parse_message(std::string_view(r).substr(0, r.size() - 1));
  ASSERT_TRUE(m.ok());
  EXPECT_TRUE(m->ok);
  EXPECT_EQ(m->id, json(5));
  EXPECT_EQ(m->body["name"], "Zoë");
  const std::string e = error_reply("q", Code::kForbidden, "no");
  auto me = parse_message(std::string_view(e).substr(0, e.size() - 1));
  ASSERT_TRUE(me.ok());
  EXPECT_FALSE(me->ok);
  EXPECT_EQ(me->error_code, "forbidden");
  EXPECT_EQ(me->error_message, "no");
  const std::string ev = event_line("scan", nlohmann::ordered_json{{"attempt", 3}});
  auto mv = parse_message(std::string_view(ev).substr(0, ev.size() - 1));
  ASSERT_TRUE(mv.ok());
  EXPECT_TRUE(mv->is_event);
  EXPECT_EQ(mv->event, "scan");
  // A request written by the client is one the daemon parses.
  const std::string q = request_line(9, Op::kHistory, json{{"user", "Ann"}, {"attempts", true}});
  const Request back = ok(std::string_view(q).substr(0, q.size() - 1));
  EXPECT_EQ(back.op, Op::kHistory);
  EXPECT_TRUE(back.attempts);
  // Invalid UTF-8 (a name from elsewhere) is replaced, never thrown.
  EXPECT_NO_THROW((void)ok_reply(1, nlohmann::ordered_json{{"name", std::string("\xff\xfe")}}));
  EXPECT_FALSE(parse_message("{\"v\":1}").ok());
  EXPECT_FALSE(parse_message("{\"v\":1,\"ok\":false,\"error\":3}").ok());
  EXPECT_FALSE(parse_message("garbage").ok());
}

}  // namespace
}  // namespace fm::proto
