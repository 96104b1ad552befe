#pragma once
// A strict, tiny XML well-formedness check for the SVG files tests read:
// one root element, balanced and properly nested tags, quoted attributes
// without '<', only the five named entities and numeric references, no stray
// '<' or '&' in text. Processing instructions and comments are skipped.
// Enough to catch what a string-built SVG gets wrong; not a full parser.

#include <cctype>
#include <optional>
#include <string>
#include <vector>

namespace ta::test {

// nullopt when well-formed, else what is wrong and where (byte offset).
inline std::optional<std::string> xmlProblem(const std::string& doc) {
  std::vector<std::string> open;
  std::size_t i = 0, roots = 0;
  const auto fail = [&](const std::string& what) { return what + " at byte " + std::to_string(i); };
  const auto nameChar = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == ':' ||
           c == '.';
  };
  const auto entityOk = [&](std::size_t at) {
    const std::size_t end = doc.find(';', at);
    if (end == std::string::npos || end - at > 10) return false;
    const std::string e = doc.substr(at + 1, end - at - 1);
    if (e == "amp" || e == "lt" || e == "gt" || e == "quot" || e == "apos") return true;
    if (e.size() > 1 && e[0] == '#') {
      for (std::size_t k = 1; k < e.size(); ++k) {
        if (!std::isxdigit(static_cast<unsigned char>(e[k])) && !(k == 1 && e[k] == 'x'))
          return false;
      }
      return true;
    }
    return false;
  };
  while (i < doc.size()) {
    const char c = doc[i];
    if (c == '&') {
      if (!entityOk(i)) return fail("bad entity");
      ++i;
      continue;
    }
    if (c != '<') {
      if (open.empty() && !std::isspace(static_cast<unsigned char>(c)))
        return fail("text outside the root");
      ++i;
      continue;
    }
    if (doc.compare(i, 2, "<?") == 0) {
      const auto end = doc.find("?>", i);
      if (end == std::string::npos) return fail("unterminated <?");
      i = end + 2;
      continue;
    }
    if (doc.compare(i, 4, "<!--") == 0) {
      const auto end = doc.find("-->", i);
      if (end == std::string::npos) return fail("unterminated comment");
      i = end + 3;
      continue;
    }
    if (doc.compare(i, 2, "</") == 0) {
      std::size_t k = i + 2;
      while (k < doc.size() && nameChar(doc[k])) ++k;
      const std::string name = doc.substr(i + 2, k - i - 2);
      while (k < doc.size() && std::isspace(static_cast<unsigned char>(doc[k]))) ++k;
      if (k >= doc.size() || doc[k] != '>') return fail("bad end tag");
      if (open.empty() || open.back() != name)
        return fail("end tag </" + name + "> does not match");
      open.pop_back();
      i = k + 1;
      continue;
    }
    std::size_t k = i + 1;
    while (k < doc.size() && nameChar(doc[k])) ++k;
    const std::string name = doc.substr(i + 1, k - i - 1);
    if (name.empty()) return fail("empty tag name");
    if (open.empty() && ++roots > 1) return fail("a second root element");
    bool self_closing = false;
    while (true) {
      while (k < doc.size() && std::isspace(static_cast<unsigned char>(doc[k]))) ++k;
      if (k >= doc.size()) return fail("unterminated tag <" + name);
      if (doc[k] == '>') break;
      if (doc.compare(k, 2, "/>") == 0) {
        self_closing = true;
        ++k;
        break;
      }
      const std::size_t a = k;
      while (k < doc.size() && nameChar(doc[k])) ++k;
      if (k == a) return fail("bad attribute in <" + name);
      if (k >= doc.size() || doc[k] != '=') return fail("attribute without a value in <" + name);
      ++k;
      if (k >= doc.size() || (doc[k] != '"' && doc[k] != '\''))
        return fail("unquoted attribute in <" + name);
      const char q = doc[k++];
      while (k < doc.size() && doc[k] != q) {
        if (doc[k] == '<') return fail("'<' in an attribute of <" + name);
        if (doc[k] == '&' && !entityOk(k)) return fail("bad entity in an attribute of <" + name);
        ++k;
      }
      if (k >= doc.size()) return fail("unterminated attribute in <" + name);
      ++k;
    }
    if (!self_closing) open.push_back(name);
    i = k + 1;
  }
  if (!open.empty()) return "unclosed <" + open.back() + ">";
  if (roots != 1) return std::string("no root element");
  return std::nullopt;
}

// How many times `needle` occurs in `text`.
inline std::size_t countOf(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (auto at = text.find(needle); at != std::string::npos;
       at = text.find(needle, at + needle.size()))
    ++n;
  return n;
}

}  // namespace ta::test
