#include "support/http_client.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

namespace ta::test {

namespace http = boost::beast::http;

struct HttpClient::Impl {
  boost::asio::io_context ioc;
  boost::asio::ip::tcp::endpoint endpoint;
  boost::asio::ip::tcp::socket socket{ioc};
  boost::beast::flat_buffer buffer;
  std::vector<std::pair<std::string, std::string>> defaults;
  bool sent = false;  // a request went out on this connection

  // Whether the server has closed the connection already, without waiting.
  bool closedNow() {
    boost::beast::error_code ec;
    socket.non_blocking(true, ec);
    char c;
    const std::size_t n = socket.read_some(boost::asio::buffer(&c, 1), ec);
    socket.non_blocking(false);
    if (n == 1) {
      auto into = buffer.prepare(1);
      *static_cast<char*>(into.data()) = c;
      buffer.commit(1);
    }
    return ec == boost::asio::error::eof || ec == boost::asio::error::connection_reset;
  }
};

std::string HttpReply::header(const std::string& name) const {
  for (const auto& [k, v] : headers) {
    if (boost::beast::iequals(k, name)) return v;
  }
  return {};
}

HttpClient::HttpClient(unsigned short port) : impl_(std::make_unique<Impl>()) {
  impl_->endpoint = {boost::asio::ip::make_address("127.0.0.1"), port};
  impl_->socket.connect(impl_->endpoint);
}

HttpClient::HttpClient(unsigned short port, const std::string& bearer) : HttpClient(port) {
  setDefaultHeader("Authorization", "Bearer " + bearer);
}

HttpClient::~HttpClient() = default;

void HttpClient::setDefaultHeader(const std::string& name, const std::string& value) {
  impl_->defaults.emplace_back(name, value);
}

HttpReply HttpClient::request(const std::string& method, const std::string& target,
                              const std::string& body,
                              const std::vector<std::pair<std::string, std::string>>& headers) {
  http::request<http::string_body> req(http::string_to_verb(method), target, 11);
  req.set(http::field::host, "127.0.0.1");
  for (const auto& [k, v] : impl_->defaults) req.set(k, v);
  for (const auto& [k, v] : headers) req.set(k, v);
  req.body() = body;
  req.prepare_payload();
  // The server closes a connection whose first request does not come within
  // its pending-header timeout (3 s from accept); a test that connected and
  // then spent longer making its data gets a new connection for it.
  if (!impl_->sent && impl_->closedNow()) {
    impl_->socket.close();
    impl_->buffer.clear();
    impl_->socket.connect(impl_->endpoint);
  }
  impl_->sent = true;
  http::write(impl_->socket, req);
  return read();
}

void HttpClient::sendRaw(const std::string& bytes) {
  impl_->sent = true;
  boost::asio::write(impl_->socket, boost::asio::buffer(bytes));
}

HttpReply HttpClient::read() {
  http::response_parser<http::string_body> parser;
  parser.body_limit(1ull << 30);
  http::read(impl_->socket, impl_->buffer, parser);
  const auto& res = parser.get();
  HttpReply reply;
  reply.status = static_cast<int>(res.result_int());
  reply.content_type = std::string(res[http::field::content_type]);
  reply.body = res.body();
  reply.keep_alive = res.keep_alive();
  for (const auto& f : res)
    reply.headers.emplace_back(std::string(f.name_string()), std::string(f.value()));
  return reply;
}

bool HttpClient::closedByPeer() {
  boost::beast::error_code ec;
  char c;
  impl_->socket.read_some(boost::asio::buffer(&c, 1), ec);
  return ec == boost::asio::error::eof || ec == boost::asio::error::connection_reset;
}

}  // namespace ta::test
