#include "http_server.hpp"

#include <atomic>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <functional>
#include <iostream>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <unordered_map>
#include <vector>

namespace ta::server {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

class Session;

// What sessions share: the service, the limits, the pool requests run on,
// and the registry that graceful shutdown walks.
struct Shared {
  Shared(const api::Service& s, HttpLimits l, net::thread_pool& pool, HttpServer::AccessLog lg)
      : service(s), limits(l), request_pool(pool), log(std::move(lg)) {}
  const api::Service& service;
  HttpLimits limits;
  net::thread_pool& request_pool;
  HttpServer::AccessLog log;
  std::atomic<bool> stopping{false};
  std::atomic<std::uint32_t> connections{0};
  std::mutex mutex;
  std::unordered_map<Session*, std::weak_ptr<Session>> sessions;
};

std::string lowerCase(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

// The list elements of a field value (comma-separated, optional whitespace
// around each, empty elements skipped), lower-cased.
std::vector<std::string> listElements(std::string_view value) {
  std::vector<std::string> out;
  while (!value.empty()) {
    const auto comma = value.find(',');
    std::string_view item = value.substr(0, comma);
    while (!item.empty() && (item.front() == ' ' || item.front() == '\t')) item.remove_prefix(1);
    while (!item.empty() && (item.back() == ' ' || item.back() == '\t')) item.remove_suffix(1);
    if (!item.empty()) out.push_back(lowerCase(item));
    if (comma == std::string_view::npos) break;
    value.remove_prefix(comma + 1);
  }
  return out;
}

// A Host value that can be uri-host [":" port] (RFC 3986 reg-name, IPv4 or
// IP-literal characters); empty is allowed (RFC 9112 §3.2).
bool isHostValue(std::string_view value) {
  for (const char c : value) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    std::string_view("-._~!$&'()*+,;=:[]%").find(c) != std::string_view::npos;
    if (!ok) return false;
  }
  return true;
}

// Why a parsed request header breaks the framing rules of RFC 9112 that
// Beast lets through, or nothing. Each is answered 400 and the connection
// closed, since where the next request begins is no longer known:
// - Transfer-Encoding (§6.1, §6.3): chunked is the only coding atlasd
//   decodes, so the codings of every Transfer-Encoding field together must
//   be exactly "chunked" (an unknown, stacked or non-final coding would
//   leave the body to be read as the next request); none in HTTP/1.0; never
//   together with Content-Length (a proxy may frame by either: refused
//   rather than the §6.3 "TE wins", so no two parties disagree).
// - Host (§3.2): exactly one in HTTP/1.1, at most one before, with a valid
//   value.
std::optional<std::string> framingProblem(const http::request_header<>& header) {
  bool has_coding_field = false;
  std::vector<std::string> codings;
  for (auto [it, end] = header.equal_range(http::field::transfer_encoding); it != end; ++it) {
    has_coding_field = true;
    for (auto& c : listElements(std::string_view(it->value().data(), it->value().size())))
      codings.push_back(std::move(c));
  }
  if (has_coding_field) {
    if (codings.size() != 1 || codings[0] != "chunked") {
      std::string list;
      for (const auto& c : codings) list += (list.empty() ? "" : ", ") + c;
      return "Transfer-Encoding '" + list.substr(0, 100) +
             "' is not supported: only chunked, once (RFC 9112 section 6.1)";
    }
    if (header.count(http::field::content_length) > 0)
      return std::string(
          "Transfer-Encoding and Content-Length together are refused (RFC 9112 section 6.3)");
    if (header.version() < 11)
      return std::string("Transfer-Encoding in an HTTP/1.0 request (RFC 9112 section 6.1)");
  }
  const auto hosts = header.count(http::field::host);
  if (hosts > 1) return std::string("more than one Host field (RFC 9112 section 3.2)");
  if (hosts == 0 && header.version() >= 11)
    return std::string("an HTTP/1.1 request needs a Host field (RFC 9112 section 3.2)");
  if (hosts == 1 && !isHostValue(std::string_view(header[http::field::host].data(),
                                                  header[http::field::host].size())))
    return std::string("Host is not host[:port] (RFC 9112 section 3.2)");
  return std::nullopt;
}

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket&& socket, Shared& shared)
      : stream_(std::move(socket)), shared_(shared), poll_timer_(stream_.get_executor()) {
    beast::error_code ec;
    const auto ep = stream_.socket().remote_endpoint(ec);
    if (!ec) remote_ = ep.address().to_string() + ":" + std::to_string(ep.port());
  }

  ~Session() {
    shared_.connections.fetch_sub(1);
    std::lock_guard lock(shared_.mutex);
    shared_.sessions.erase(this);
  }

  void start() {
    {
      std::lock_guard lock(shared_.mutex);
      shared_.sessions.emplace(this, weak_from_this());
    }
    net::dispatch(stream_.get_executor(), [self = shared_from_this()] { self->doReadHeader(); });
  }

  // Called on shutdown: an idle connection is closed now, a busy one after
  // its response is written.
  void shutdownIfIdle() {
    net::post(stream_.get_executor(), [self = shared_from_this()] {
      if (self->idle_) self->doClose();
    });
  }

 private:
  void doReadHeader() {
    if (shared_.stopping) return doClose();
    idle_ = true;
    if (buffer_.size() > 0) return startHeader();  // a pipelined request is already here
    // Idle until the first byte, under the idle timeout; then the whole
    // header must arrive within the header deadline (slow clients are cut).
    stream_.expires_after(std::chrono::milliseconds(shared_.limits.idle_timeout_ms));
    stream_.async_read_some(buffer_.prepare(4096),
                            [self = shared_from_this()](beast::error_code ec, std::size_t n) {
                              if (ec) return self->doClose();
                              self->buffer_.commit(n);
                              self->startHeader();
                            });
  }

  void startHeader() {
    parser_.emplace();
    // Beast's header_limit bounds only the bytes not yet parsed (it forgets
    // the request line and the fields of earlier reads): parseHeader counts
    // the whole block itself, and Beast's check is a backstop.
    parser_->header_limit(shared_.limits.header_limit_bytes);
    parser_->body_limit(shared_.limits.body_limit_bytes);
    header_bytes_ = 0;
    stream_.expires_after(std::chrono::milliseconds(shared_.limits.header_timeout_ms));
    parseHeader();
  }

  // Feeds the buffered bytes to the parser until the header is complete,
  // reading more while it is not. The header block (request line, fields,
  // every CRLF) may be at most header_limit_bytes (431 past it).
  void parseHeader() {
    const std::uint64_t limit = shared_.limits.header_limit_bytes;
    beast::error_code ec;
    while (buffer_.size() > 0 && !parser_->is_header_done()) {
      const std::size_t used = parser_->put(buffer_.data(), ec);
      buffer_.consume(used);
      header_bytes_ += used;
      if (ec == http::error::need_more) {
        ec = {};
        break;
      }
      if (ec) return onReadHeader(ec);
    }
    if (parser_->is_header_done()) {
      if (header_bytes_ > limit) return onReadHeader(http::error::header_limit);
      return onReadHeader({});
    }
    // Incomplete: everything buffered belongs to the header, which needs at
    // least one byte more.
    if (header_bytes_ + buffer_.size() >= limit) return onReadHeader(http::error::header_limit);
    stream_.async_read_some(buffer_.prepare(4096),
                            [self = shared_from_this()](beast::error_code read_ec, std::size_t n) {
                              if (read_ec) return self->onReadHeader(read_ec);
                              self->buffer_.commit(n);
                              self->parseHeader();
                            });
  }

  void onReadHeader(beast::error_code ec) {
    idle_ = false;
    route_ = {};
    started_ = Clock::now();
    // Even a refused request is logged with its method and path when its
    // request line was read.
    const auto& header = parser_->get();
    method_ = std::string(header.method_string());
    path_ = std::string(header.target().substr(0, header.target().find('?'))).substr(0, 256);
    if (ec == http::error::end_of_stream || ec == net::error::operation_aborted ||
        ec == beast::error::timeout || ec == net::error::eof) {
      return doClose();
    }
    if (ec == http::error::header_limit) {
      return sendError(
          431, "request_header_fields_too_large",
          "header block exceeds " + std::to_string(shared_.limits.header_limit_bytes) + " bytes");
    }
    if (ec == http::error::body_limit) {  // Content-Length alone was over the limit
      return sendError(413, "payload_too_large",
                       "body exceeds the limit of " +
                           std::to_string(shared_.limits.body_limit_bytes) + " bytes");
    }
    if (ec) return sendError(400, "bad_request", "malformed HTTP request: " + ec.message());
    if (const auto framing = framingProblem(header)) return sendError(400, "bad_request", *framing);
    if (header.target().size() > shared_.limits.uri_limit_bytes) {
      path_ = path_.substr(0, 64);
      return sendError(
          414, "uri_too_long",
          "request target exceeds " + std::to_string(shared_.limits.uri_limit_bytes) + " bytes");
    }
    // Answer 413 from the header alone: the body is never read.
    if (const auto length = parser_->content_length();
        length && *length > shared_.limits.body_limit_bytes) {
      return sendError(413, "payload_too_large",
                       "body of " + std::to_string(*length) + " bytes exceeds the limit of " +
                           std::to_string(shared_.limits.body_limit_bytes));
    }
    stream_.expires_after(std::chrono::milliseconds(shared_.limits.body_timeout_ms));
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&Session::onReadBody, shared_from_this()));
  }

  void onReadBody(beast::error_code ec, std::size_t) {
    if (ec == http::error::body_limit) {
      return sendError(413, "payload_too_large",
                       "body exceeds the limit of " +
                           std::to_string(shared_.limits.body_limit_bytes) + " bytes");
    }
    if (ec == beast::error::timeout || ec == http::error::end_of_stream || ec == net::error::eof ||
        ec == net::error::operation_aborted) {
      return doClose();
    }
    if (ec) return sendError(400, "bad_request", "malformed HTTP body: " + ec.message());
    stream_.expires_never();

    auto message = parser_->release();
    keep_alive_ = message.keep_alive();
    head_ = message.method() == http::verb::head;
    auto request = std::make_shared<api::Request>();
    request->method = std::string(message.method_string());
    request->target = std::string(message.target());
    for (const auto& field : message) {
      request->headers.emplace_back(
          lowerCase(std::string_view(field.name_string().data(), field.name_string().size())),
          std::string(field.value()));
    }
    request->body = std::move(message.body());
    // The api may touch the database: it runs on the request pool, and the
    // answer comes back to this connection's strand.
    net::post(shared_.request_pool, [self = shared_from_this(), request] {
      api::Response response = self->shared_.service.handle(*request);
      net::post(self->stream_.get_executor(), [self, response = std::move(response)]() mutable {
        self->answer(std::move(response));
      });
    });
  }

  // On the strand: send a response, or keep polling a deferred one.
  void answer(api::Response response) {
    // The polls' answers come from the same route as the first one.
    if (!response.route.empty()) route_ = response.route;
    if (!response.deferred) return sendResponse(std::move(response));
    auto deferred = std::move(response.deferred);
    poll_timer_.expires_after(deferred->interval);
    poll_timer_.async_wait([self = shared_from_this(), deferred](beast::error_code) {
      // A shutdown answers every long poll now, with what there is.
      const bool last = self->shared_.stopping || Clock::now() >= deferred->deadline;
      net::post(self->shared_.request_pool, [self, deferred, last] {
        std::optional<api::Response> ready;
        try {
          ready = deferred->poll(last);
        } catch (const std::exception& e) {
          ready = api::problem(500, "internal", std::string("unexpected error: ") + e.what());
        }
        if (!ready && last)
          ready = api::problem(500, "internal", "a long poll did not answer at its deadline");
        api::Response next;
        if (ready) {
          next = std::move(*ready);
        } else {
          next.deferred = deferred;
        }
        net::post(self->stream_.get_executor(),
                  [self, next = std::move(next)]() mutable { self->answer(std::move(next)); });
      });
    });
  }

  void sendError(int status, std::string_view title, const std::string& detail) {
    keep_alive_ = false;
    linger_ = true;
    sendResponse(api::problem(status, title, detail));
  }

  void sendResponse(api::Response response) {
    auto res = std::make_shared<http::response<http::string_body>>();
    res->result(static_cast<unsigned>(response.status));
    res->version(11);
    res->set(http::field::server, "atlasd");
    res->set(http::field::content_type, response.content_type);
    for (const auto& [name, value] : response.headers) res->set(name, value);
    const bool keep = keep_alive_ && !shared_.stopping;
    res->keep_alive(keep);
    status_ = response.status;
    if (!response.route.empty()) route_ = response.route;
    res->body() = std::move(response.body);
    res->prepare_payload();
    if (head_) res->body().clear();  // Content-Length stays that of GET
    bytes_ = res->body().size();
    response_ = res;
    stream_.expires_after(std::chrono::milliseconds(shared_.limits.body_timeout_ms));
    http::async_write(stream_, *res,
                      beast::bind_front_handler(&Session::onWrite, shared_from_this(), keep));
  }

  void onWrite(bool keep, beast::error_code ec, std::size_t) {
    if (shared_.log) {
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - started_).count();
      shared_.log({method_, path_, std::string(route_), status_, bytes_, ms, remote_});
    }
    response_.reset();
    head_ = false;
    if (!ec && linger_) return lingerThenClose();
    if (ec || !keep) return doClose();
    doReadHeader();
  }

  // After an error answer the client may still be sending (a body that was
  // never read): closing with unread bytes makes the kernel send RST, which
  // can destroy the answer before the client has read it. So close in stages
  // (RFC 9112 section 9.6): half-close, then discard what still comes until
  // the client closes or kLingerMs have passed.
  static constexpr int kLingerMs = 1000;
  void lingerThenClose() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    if (ec) return doClose();
    buffer_.consume(buffer_.size());
    stream_.expires_after(std::chrono::milliseconds(kLingerMs));
    doDiscard();
  }

  void doDiscard() {
    stream_.async_read_some(buffer_.prepare(4096),
                            [self = shared_from_this()](beast::error_code ec, std::size_t) {
                              if (ec) return self->doClose();
                              self->doDiscard();  // never committed: discarded
                            });
  }

  void doClose() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    stream_.close();
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  Shared& shared_;
  net::steady_timer poll_timer_;  // paces the polls of a deferred answer
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<void> response_;
  std::string remote_;
  std::string method_;
  std::string path_;
  std::string_view route_;  // static storage (the api's route table)
  int status_ = 0;
  std::size_t bytes_ = 0;
  std::uint64_t header_bytes_ = 0;  // of the header being read, as parsed so far
  bool keep_alive_ = false;
  bool head_ = false;
  bool idle_ = false;
  bool linger_ = false;  // the answer was an error: half-close, drain, then close
  Clock::time_point started_ = Clock::now();
};

}  // namespace

struct HttpServer::Impl {
  Impl(HttpServerConfig c, const api::Service& service, AccessLog log)
      : config(std::move(c)),
        ioc(config.io_threads),
        request_pool(static_cast<std::size_t>(config.request_threads)),
        acceptor(net::make_strand(ioc)),
        signals(ioc, SIGINT, SIGTERM),
        shared(service, config.limits, request_pool, std::move(log)) {}

  void doAccept() {
    acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
      if (ec) {
        if (ec == net::error::operation_aborted || !acceptor.is_open()) return;
        return doAccept();  // e.g. EMFILE: keep serving the others
      }
      if (shared.connections.fetch_add(1) >= config.limits.max_connections) {
        shared.connections.fetch_sub(1);
        beast::error_code ignored;
        socket.close(ignored);
      } else {
        std::make_shared<Session>(std::move(socket), shared)->start();
      }
      doAccept();
    });
  }

  void beginShutdown() {
    if (shared.stopping.exchange(true)) return;
    net::post(acceptor.get_executor(), [this] {
      beast::error_code ec;
      acceptor.close(ec);
    });
    signals.cancel();
    std::vector<std::shared_ptr<Session>> live;
    {
      std::lock_guard lock(shared.mutex);
      for (auto& [ptr, weak] : shared.sessions) {
        if (auto s = weak.lock()) live.push_back(std::move(s));
      }
    }
    for (auto& s : live) s->shutdownIfIdle();
  }

  HttpServerConfig config;
  net::io_context ioc;
  net::thread_pool request_pool;
  tcp::acceptor acceptor;
  net::signal_set signals;
  Shared shared;
};

HttpServer::HttpServer(HttpServerConfig config, const api::Service& service, AccessLog log)
    : impl_(std::make_unique<Impl>(std::move(config), service, std::move(log))) {}

HttpServer::~HttpServer() = default;

Result<std::uint16_t> HttpServer::start() {
  beast::error_code ec;
  const auto address = net::ip::make_address(impl_->config.host, ec);
  if (ec) return Error::invalid("listen", "not an IP address: '" + impl_->config.host + "'");
  const tcp::endpoint endpoint(address, impl_->config.port);
  auto& acceptor = impl_->acceptor;
  acceptor.open(endpoint.protocol(), ec);
  if (!ec) acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) acceptor.bind(endpoint, ec);
  if (!ec) acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) {
    return Error::io("listen", "cannot listen on " + impl_->config.host + ":" +
                                   std::to_string(impl_->config.port) + ": " + ec.message());
  }
  impl_->signals.async_wait([this](beast::error_code wait_ec, int) {
    if (!wait_ec) impl_->beginShutdown();
  });
  impl_->doAccept();
  return acceptor.local_endpoint().port();
}

void HttpServer::stop() {
  net::post(impl_->ioc, [this] { impl_->beginShutdown(); });
}

void HttpServer::run(std::uint32_t drain_ms) {
  // A watchdog: once shutdown has begun, it lets the loop end by itself when
  // the last connection is gone, and stops it after drain_ms regardless.
  net::steady_timer watchdog(impl_->ioc);
  std::optional<Clock::time_point> stop_at;
  std::function<void()> tick = [&] {
    watchdog.expires_after(std::chrono::milliseconds(100));
    watchdog.async_wait([&](beast::error_code ec) {
      if (ec) return;
      if (impl_->shared.stopping) {
        if (!stop_at) stop_at = Clock::now() + std::chrono::milliseconds(drain_ms);
        if (impl_->shared.connections == 0) return;  // nothing left: the loop runs dry
        if (Clock::now() >= *stop_at) return impl_->ioc.stop();
      }
      tick();
    });
  };
  tick();

  std::vector<std::thread> threads;
  const int n = std::max(1, impl_->config.io_threads);
  threads.reserve(static_cast<std::size_t>(n - 1));
  for (int i = 1; i < n; ++i) threads.emplace_back([this] { impl_->ioc.run(); });
  impl_->ioc.run();
  for (auto& t : threads) t.join();
  impl_->request_pool.join();
}

}  // namespace ta::server
