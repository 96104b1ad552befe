#include "multipart.hpp"

#include <algorithm>
#include <optional>

#include "query.hpp"

namespace ta::api {
namespace {

constexpr std::size_t kMaxPartHeaderBytes = 8192;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// RFC 2046 bchars, less the space (a trailing space is not allowed anyway).
bool boundaryChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
         std::string_view("'()+_,-./:=?").find(c) != std::string_view::npos;
}

struct Parameter {
  std::string name;  // lower-case
  std::string value;
};

// `type; a=b; c="d e"` -> the type (lower-case) and its parameters.
Result<std::pair<std::string, std::vector<Parameter>>> splitParameters(std::string_view text,
                                                                       const std::string& where) {
  const auto semi = text.find(';');
  std::pair<std::string, std::vector<Parameter>> out{asciiLower(trim(text.substr(0, semi))), {}};
  std::size_t i = semi == std::string_view::npos ? text.size() : semi + 1;
  while (i < text.size()) {
    while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
    const auto eq = text.find('=', i);
    if (eq == std::string_view::npos)
      return Error::invalid(where, "parameter without '=' in " + quoteInput(text));
    Parameter p{asciiLower(trim(text.substr(i, eq - i))), {}};
    i = eq + 1;
    if (i < text.size() && text[i] == '"') {
      ++i;
      bool closed = false;
      while (i < text.size()) {
        const char c = text[i++];
        if (c == '"') {
          closed = true;
          break;
        }
        if (c == '\\' && i < text.size()) {
          p.value += text[i++];
        } else {
          p.value += c;
        }
      }
      if (!closed)
        return Error::invalid(where, "unterminated quoted string in " + quoteInput(text));
      while (i < text.size() && text[i] != ';') {
        if (text[i] != ' ' && text[i] != '\t') {
          return Error::invalid(where, "text after a quoted string in " + quoteInput(text));
        }
        ++i;
      }
    } else {
      const auto end = std::min(text.find(';', i), text.size());
      p.value = std::string(trim(text.substr(i, end - i)));
      i = end;
    }
    if (i < text.size()) ++i;  // the ';'
    if (p.name.empty())
      return Error::invalid(where, "parameter without a name in " + quoteInput(text));
    out.second.push_back(std::move(p));
  }
  return out;
}

const std::string* findParameter(const std::vector<Parameter>& params, std::string_view name) {
  for (const auto& p : params) {
    if (p.name == name) return &p.value;
  }
  return nullptr;
}

Result<MultipartPart> parsePartHeaders(std::string_view headers, std::size_t index) {
  const std::string where = "body.part[" + std::to_string(index) + "]";
  MultipartPart part;
  bool disposition = false;
  while (!headers.empty()) {
    const auto eol = headers.find("\r\n");
    const std::string_view line = headers.substr(0, eol);
    headers.remove_prefix(eol == std::string_view::npos ? headers.size() : eol + 2);
    const auto colon = line.find(':');
    if (colon == std::string_view::npos || colon == 0) {
      return Error::invalid(where, "malformed part header " + quoteInput(line));
    }
    const std::string name = asciiLower(trim(line.substr(0, colon)));
    const std::string_view value = trim(line.substr(colon + 1));
    if (name == "content-disposition") {
      TA_ASSIGN_OR_RETURN(auto split, splitParameters(value, where));
      if (split.first != "form-data") {
        return Error::invalid(
            where, "Content-Disposition is " + quoteInput(split.first) + ", not form-data");
      }
      const auto* n = findParameter(split.second, "name");
      if (n == nullptr || n->empty())
        return Error::invalid(where, "Content-Disposition has no name");
      part.name = *n;
      if (const auto* f = findParameter(split.second, "filename")) part.filename = *f;
      disposition = true;
    } else if (name == "content-type") {
      TA_ASSIGN_OR_RETURN(auto split, splitParameters(value, where));
      part.content_type = std::move(split.first);
    }
  }
  if (!disposition) return Error::invalid(where, "part without a Content-Disposition header");
  return part;
}

}  // namespace

Result<std::string> multipartBoundary(std::string_view content_type) {
  TA_ASSIGN_OR_RETURN(auto split, splitParameters(content_type, "Content-Type"));
  if (split.first != "multipart/form-data") {
    return Error::unsupported("Content-Type",
                              "expected multipart/form-data, got " +
                                  quoteInput(split.first.empty() ? "nothing" : split.first));
  }
  const auto* boundary = findParameter(split.second, "boundary");
  if (boundary == nullptr)
    return Error::invalid("Content-Type", "multipart/form-data without a boundary");
  if (boundary->empty() || boundary->size() > 70 ||
      !std::all_of(boundary->begin(), boundary->end(), boundaryChar)) {
    return Error::invalid("Content-Type", "malformed multipart boundary " + quoteInput(*boundary));
  }
  return *boundary;
}

Result<std::vector<MultipartPart>> parseMultipart(std::string_view body,
                                                  std::string_view boundary) {
  const std::string dash = "--" + std::string(boundary);
  const std::string delimiter = "\r\n" + dash;
  // The first delimiter may open the body; anything before it is preamble.
  std::size_t pos;
  if (body.substr(0, dash.size()) == dash) {
    pos = dash.size();
  } else {
    const auto first = body.find(delimiter);
    if (first == std::string_view::npos)
      return Error::invalid("body", "no multipart boundary in the body");
    pos = first + delimiter.size();
  }
  std::vector<MultipartPart> parts;
  while (true) {
    // After a delimiter: "--" closes, else optional padding and CRLF.
    if (body.substr(pos, 2) == "--") return parts;
    while (pos < body.size() && (body[pos] == ' ' || body[pos] == '\t')) ++pos;
    if (body.substr(pos, 2) != "\r\n")
      return Error::invalid("body", "malformed multipart delimiter line");
    pos += 2;
    if (parts.size() == kMaxMultipartParts) {
      return Error::invalid("body", "more than " + std::to_string(kMaxMultipartParts) + " parts");
    }
    const auto header_end = body.find("\r\n\r\n", pos);
    const bool no_headers = body.substr(pos, 2) == "\r\n";
    if (!no_headers &&
        (header_end == std::string_view::npos || header_end - pos > kMaxPartHeaderBytes)) {
      return Error::invalid(
          "body.part[" + std::to_string(parts.size()) + "]",
          "part headers missing or longer than " + std::to_string(kMaxPartHeaderBytes) + " bytes");
    }
    const std::string_view headers =
        no_headers ? std::string_view{} : body.substr(pos, header_end - pos);
    TA_ASSIGN_OR_RETURN(auto part, parsePartHeaders(headers, parts.size()));
    const std::size_t content = no_headers ? pos + 2 : header_end + 4;
    const auto next = body.find(delimiter, content);
    if (next == std::string_view::npos) {
      return Error::invalid("body", "part " + quoteInput(part.name) +
                                        " is not closed by a boundary (truncated upload?)");
    }
    part.body = body.substr(content, next - content);
    for (const auto& p : parts) {
      if (p.name == part.name)
        return Error::invalid("body", "part " + quoteInput(part.name) + " appears twice");
    }
    parts.push_back(std::move(part));
    pos = next + delimiter.size();
  }
}

}  // namespace ta::api
