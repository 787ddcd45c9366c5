#include "algo/stats/cfa_syntax.h"

#include <algorithm>
#include <cctype>

namespace fm::stats {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

bool is_identifier(std::string_view s) {
  if (s.empty()) return false;
  const auto c0 = static_cast<unsigned char>(s.front());
  if (!(std::isalpha(c0) || c0 == '_' || c0 == '.')) return false;
  return std::all_of(s.begin(), s.end(), [](char ch) {
    const auto c = static_cast<unsigned char>(ch);
    return std::isalnum(c) || c == '_' || c == '.';
  });
}

Error syntax_error(const std::string& what, std::string_view stmt) {
  return make_error(ErrorCode::kParse, "model syntax: " + what + " in \"" + std::string(stmt) + "\"");
}

std::vector<std::string_view> statements(std::string_view text) {
  std::vector<std::string_view> out;
  while (!text.empty()) {
    const std::size_t eol = text.find('\n');
    std::string_view line = text.substr(0, eol);
    text = eol == std::string_view::npos ? std::string_view{} : text.substr(eol + 1);
    line = line.substr(0, line.find('#'));
    while (true) {
      const std::size_t semi = line.find(';');
      out.push_back(line.substr(0, semi));
      if (semi == std::string_view::npos) break;
      line = line.substr(semi + 1);
    }
  }
  return out;
}

}  // namespace

Result<CfaModel> parse_cfa_syntax(std::string_view text) {
  CfaModel m;
  for (std::string_view raw : statements(text)) {
    const std::string_view stmt = trim(raw);
    if (stmt.empty()) continue;
    const std::size_t op = stmt.find("=~");
    if (op == std::string_view::npos) {
      const bool other = stmt.find('~') != std::string_view::npos || stmt.find(":=") != std::string_view::npos;
      return other ? make_error(ErrorCode::kUnsupported, "model syntax: only measurement statements (=~) are "
                                                         "supported, not \"" + std::string(stmt) + "\"")
                   : syntax_error("expected `factor =~ x1 + x2`", stmt);
    }
    const std::string_view lhs = trim(stmt.substr(0, op));
    if (!is_identifier(lhs)) return syntax_error("bad factor name", stmt);
    if (std::find(m.factors.begin(), m.factors.end(), lhs) != m.factors.end()) {
      return syntax_error("factor `" + std::string(lhs) + "` defined twice", stmt);
    }
    std::vector<int> ind;
    std::string_view rest = stmt.substr(op + 2);
    while (true) {
      const std::size_t plus = rest.find('+');
      const std::string_view term = trim(rest.substr(0, plus));
      if (term.find('*') != std::string_view::npos) {
        return make_error(ErrorCode::kUnsupported, "model syntax: modifiers such as `2*x` are not supported in \"" +
                                                       std::string(stmt) + "\"");
      }
      if (!is_identifier(term)) return syntax_error("bad indicator name `" + std::string(term) + "`", stmt);
      auto it = std::find(m.observed.begin(), m.observed.end(), term);
      if (it == m.observed.end()) {
        m.observed.emplace_back(term);
        it = m.observed.end() - 1;
      }
      const int idx = static_cast<int>(it - m.observed.begin());
      if (std::find(ind.begin(), ind.end(), idx) != ind.end()) {
        return syntax_error("indicator `" + std::string(term) + "` listed twice", stmt);
      }
      ind.push_back(idx);
      if (plus == std::string_view::npos) break;
      rest = rest.substr(plus + 1);
    }
    m.factors.emplace_back(lhs);
    m.indicators.push_back(std::move(ind));
  }
  if (m.factors.empty()) return make_error(ErrorCode::kParse, "model syntax: no `factor =~ ...` statement");
  for (const std::string& f : m.factors) {
    if (std::find(m.observed.begin(), m.observed.end(), f) != m.observed.end()) {
      return make_error(ErrorCode::kUnsupported, "model syntax: factor `" + f +
                                                     "` is used as an indicator (higher-order factors are not supported)");
    }
  }
  return m;
}

}  // namespace fm::stats
