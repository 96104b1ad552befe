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
#include <thread>
#include <unordered_map>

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
    if (buffer_.size() > 0) return readHeader();  // a pipelined request is already here
    // Idle until the first byte, under the idle timeout; then the whole
    // header must arrive within the header deadline (slow clients are cut).
    stream_.expires_after(std::chrono::milliseconds(shared_.limits.idle_timeout_ms));
    stream_.async_read_some(buffer_.prepare(4096),
                            [self = shared_from_this()](beast::error_code ec, std::size_t n) {
                              if (ec) return self->doClose();
                              self->buffer_.commit(n);
                              self->readHeader();
                            });
  }

  void readHeader() {
    parser_.emplace();
    parser_->header_limit(shared_.limits.header_limit_bytes);
    parser_->body_limit(shared_.limits.body_limit_bytes);
    stream_.expires_after(std::chrono::milliseconds(shared_.limits.header_timeout_ms));
    http::async_read_header(stream_, buffer_, *parser_,
                            beast::bind_front_handler(&Session::onReadHeader, shared_from_this()));
  }

  void onReadHeader(beast::error_code ec, std::size_t) {
    idle_ = false;
    route_ = {};
    started_ = Clock::now();
    if (ec == http::error::end_of_stream || ec == net::error::operation_aborted ||
        ec == beast::error::timeout || ec == net::error::eof) {
      return doClose();
    }
    if (ec == http::error::header_limit) {
      return sendError(
          431, "request_header_fields_too_large",
          "headers exceed " + std::to_string(shared_.limits.header_limit_bytes) + " bytes");
    }
    if (ec == http::error::body_limit) {  // Content-Length alone was over the limit
      return sendError(413, "payload_too_large",
                       "body exceeds the limit of " +
                           std::to_string(shared_.limits.body_limit_bytes) + " bytes");
    }
    if (ec) return sendError(400, "bad_request", "malformed HTTP request: " + ec.message());
    const auto& header = parser_->get();
    method_ = std::string(header.method_string());
    path_ = std::string(header.target().substr(0, header.target().find('?')));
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
    if (ec || !keep) return doClose();
    doReadHeader();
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
  bool keep_alive_ = false;
  bool head_ = false;
  bool idle_ = false;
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
