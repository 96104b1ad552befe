#pragma once
// A small synchronous HTTP/1.1 client over Boost.Beast for integration tests.

#include <string>
#include <utility>
#include <vector>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

namespace ta::test {

struct HttpReply {
  int status = 0;
  std::string content_type;
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  bool keep_alive = false;

  std::string header(const std::string& name) const {
    for (const auto& [k, v] : headers) {
      if (boost::beast::iequals(k, name)) return v;
    }
    return {};
  }
};

class HttpClient {
 public:
  explicit HttpClient(unsigned short port) : socket_(ioc_) {
    const boost::asio::ip::tcp::endpoint ep(boost::asio::ip::make_address("127.0.0.1"), port);
    socket_.connect(ep);
  }

  // Sends "Authorization: Bearer <bearer>" with every request.
  HttpClient(unsigned short port, const std::string& bearer) : HttpClient(port) {
    setDefaultHeader("Authorization", "Bearer " + bearer);
  }

  // A header sent with every request (unless the request sets it itself),
  // e.g. "Authorization".
  void setDefaultHeader(const std::string& name, const std::string& value) { defaults_.emplace_back(name, value); }

  HttpReply request(const std::string& method, const std::string& target, const std::string& body = {},
                    const std::vector<std::pair<std::string, std::string>>& headers = {}) {
    namespace http = boost::beast::http;
    http::request<http::string_body> req(http::string_to_verb(method), target, 11);
    req.set(http::field::host, "127.0.0.1");
    for (const auto& [k, v] : defaults_) req.set(k, v);
    for (const auto& [k, v] : headers) req.set(k, v);
    req.body() = body;
    req.prepare_payload();
    http::write(socket_, req);
    return read();
  }

  // Sends raw bytes (for malformed or partial requests).
  void sendRaw(const std::string& bytes) { boost::asio::write(socket_, boost::asio::buffer(bytes)); }

  HttpReply read() {
    namespace http = boost::beast::http;
    http::response_parser<http::string_body> parser;
    parser.body_limit(1ull << 30);
    http::read(socket_, buffer_, parser);
    const auto& res = parser.get();
    HttpReply reply;
    reply.status = static_cast<int>(res.result_int());
    reply.content_type = std::string(res[http::field::content_type]);
    reply.body = res.body();
    reply.keep_alive = res.keep_alive();
    for (const auto& f : res) reply.headers.emplace_back(std::string(f.name_string()), std::string(f.value()));
    return reply;
  }

  // True when the server has closed the connection (a read returns EOF).
  bool closedByPeer() {
    boost::beast::error_code ec;
    char c;
    socket_.read_some(boost::asio::buffer(&c, 1), ec);
    return ec == boost::asio::error::eof || ec == boost::asio::error::connection_reset;
  }

 private:
  boost::asio::io_context ioc_;
  boost::asio::ip::tcp::socket socket_;
  boost::beast::flat_buffer buffer_;
  std::vector<std::pair<std::string, std::string>> defaults_;
};

}  // namespace ta::test
