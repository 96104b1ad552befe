#include "http_server.hpp"

#include <algorithm>
#include <atomic>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/asio/write.hpp>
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
#include <utility>
#include <vector>

#include "client_address.hpp"
#include "connection_slots.hpp"
#include "content_coding.hpp"
#include "http_framing.hpp"
#include "ta/storage/change_feed.hpp"

namespace ta::server {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

class Session;

// Bytes held in memory at once by all connections together: the request
// bodies (HttpLimits::body_budget_bytes), the answers to pending connections
// (HttpLimits::pending_output_budget_bytes).
class ByteBudget {
 public:
  explicit ByteBudget(std::uint64_t limit_bytes) : limit_bytes_(limit_bytes) {}
  bool take(std::uint64_t bytes) {
    std::uint64_t used = used_bytes_.load();
    do {
      if (bytes > limit_bytes_ || used > limit_bytes_ - bytes) return false;
    } while (!used_bytes_.compare_exchange_weak(used, used + bytes));
    return true;
  }
  void give(std::uint64_t bytes) { used_bytes_.fetch_sub(bytes); }

 private:
  const std::uint64_t limit_bytes_;
  std::atomic<std::uint64_t> used_bytes_{0};
};

// A share of a ByteBudget, given back when what it was taken for (a request
// and so its body, an answer) is gone.
class BudgetShare {
 public:
  BudgetShare() = default;
  explicit BudgetShare(ByteBudget& budget) : budget_(&budget) {}
  BudgetShare(BudgetShare&& o) noexcept
      : budget_(std::exchange(o.budget_, nullptr)), bytes_(std::exchange(o.bytes_, 0)) {}
  BudgetShare& operator=(BudgetShare&& o) noexcept {
    if (this != &o) {
      release();
      budget_ = std::exchange(o.budget_, nullptr);
      bytes_ = std::exchange(o.bytes_, 0);
    }
    return *this;
  }
  ~BudgetShare() { release(); }

  // Holds at least `bytes` in all; false (holding what it held) when the
  // budget has no room.
  bool growTo(std::uint64_t bytes) {
    if (bytes <= bytes_) return true;
    if (!budget_->take(bytes - bytes_)) return false;
    bytes_ = bytes;
    return true;
  }
  std::uint64_t bytes() const { return bytes_; }
  void release() {
    if (budget_ && bytes_ > 0) budget_->give(bytes_);
    bytes_ = 0;
  }

 private:
  ByteBudget* budget_ = nullptr;
  std::uint64_t bytes_ = 0;
};

// The slot limits, each at most the one above it (a --max-connections of
// 64 with the default --max-pending-connections of 128 means 64).
SlotLimits effectiveSlots(const HttpLimits& l) {
  SlotLimits s;
  s.max_connections = l.max_connections;
  s.max_pending = std::min(l.max_pending_connections, l.max_connections);
  s.max_pending_per_address = std::min(l.max_connections_per_address, s.max_pending);
  return s;
}

std::vector<Cidr> parsedCidrs(const std::vector<std::string>& texts) {
  std::vector<Cidr> out;
  for (const auto& t : texts) {
    if (auto c = parseCidr(t); c.ok()) out.push_back(*c);
  }
  return out;
}

// What sessions share: the service, the limits, the pool requests run on,
// the connection slots and body budget, and the registry that eviction and
// graceful shutdown walk.
struct Shared {
  Shared(const api::Service& s, const HttpServerConfig& c, net::thread_pool& pool,
         HttpServer::AccessLog lg)
      : service(s),
        limits(c.limits),
        request_pool(pool),
        log(std::move(lg)),
        trusted(parsedCidrs(c.trusted_proxies)),
        slots(effectiveSlots(c.limits)),
        bodies(c.limits.body_budget_bytes),
        pending_output(c.limits.pending_output_budget_bytes) {}
  const api::Service& service;
  HttpLimits limits;
  net::thread_pool& request_pool;
  HttpServer::AccessLog log;
  std::vector<Cidr> trusted;
  ConnectionSlots slots;
  ByteBudget bodies;
  ByteBudget pending_output;
  std::atomic<bool> stopping{false};
  std::atomic<std::uint32_t> connections{0};
  std::mutex mutex;
  std::unordered_map<ConnectionSlots::Id, std::weak_ptr<Session>> sessions;
  // Change notices heard so far (HttpServer::wake): a poll that began
  // before the latest one looks again at once, so a notice that came while
  // it read the database is not lost.
  std::atomic<std::uint64_t> notices{0};
  // The sessions waiting on a deferred answer, with the topic that may
  // settle it (api::Deferred::topic), under wait_mutex.
  std::mutex wait_mutex;
  std::unordered_map<ConnectionSlots::Id, std::pair<std::weak_ptr<Session>, std::string>> waiting;
  api::Metrics* metrics = nullptr;  // its gauge of waiting polls, when set

  void listWaiting(ConnectionSlots::Id slot, std::weak_ptr<Session> session, std::string topic) {
    std::lock_guard lock(wait_mutex);
    waiting[slot] = {std::move(session), std::move(topic)};
    if (metrics) metrics->setWaitingPolls(waiting.size());
  }
  void unlistWaiting(ConnectionSlots::Id slot) {
    std::lock_guard lock(wait_mutex);
    waiting.erase(slot);
    if (metrics) metrics->setWaitingPolls(waiting.size());
  }
  std::size_t waitingPolls() {
    std::lock_guard lock(wait_mutex);
    return waiting.size();
  }
};

// The address of a peer without its port, IPv4-mapped IPv6 as IPv4.
std::string peerAddress(const tcp::endpoint& ep) {
  auto a = ep.address();
  if (a.is_v6() && a.to_v6().is_v4_mapped())
    a = net::ip::make_address_v4(net::ip::v4_mapped, a.to_v6());
  return a.to_string();
}

// The fields of a request's header as the api sees them (names lower-case).
std::shared_ptr<api::Request> apiRequestOf(const http::request_header<>& header) {
  auto request = std::make_shared<api::Request>();
  request->method = std::string(header.method_string());
  request->target = std::string(header.target());
  for (const auto& field : header) {
    request->headers.emplace_back(
        lowerCase(std::string_view(field.name_string().data(), field.name_string().size())),
        std::string(field.value()));
  }
  return request;
}

template <typename Name>
std::vector<std::string> valuesOf(const http::request_header<>& header, Name name) {
  std::vector<std::string> out;
  for (auto [it, end] = header.equal_range(name); it != end; ++it) out.emplace_back(it->value());
  return out;
}

// Answers are written in steps; each kSendStepBytes of one must be taken
// by the client within HttpLimits::send_timeout_ms, so a big answer to a
// slow but reading client goes through and a client that stops reading is
// cut off in one timeout.
constexpr std::uint64_t kSendStepBytes = 1 << 20;

// Answers up to this size (health checks, problems, JSON pages) go to a
// pending connection outside its output budget: a refusal is always sent.
constexpr std::uint64_t kSmallAnswerBytes = 64 << 10;

// A chunked body's share of the body budget is taken in steps of this,
// ahead of the bytes.
constexpr std::uint64_t kChunkedBudgetStepBytes = 64 << 10;

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket&& socket, Shared& shared, ConnectionSlots::Id slot, std::string peer)
      : stream_(std::move(socket)),
        shared_(shared),
        poll_timer_(stream_.get_executor()),
        slot_(slot),
        peer_(std::move(peer)),
        behind_proxy_(inNetworks(peer_, shared.trusted)),
        reservation_(shared.bodies),
        output_share_(shared.pending_output) {
    beast::error_code ec;
    const auto ep = stream_.socket().remote_endpoint(ec);
    if (!ec) remote_ = ep.address().to_string() + ":" + std::to_string(ep.port());
    // What a client that never reads can make the kernel hold for it.
    stream_.socket().set_option(
        net::socket_base::send_buffer_size(static_cast<int>(shared_.limits.send_buffer_bytes)), ec);
  }

  ~Session() {
    shared_.slots.close(slot_);
    shared_.connections.fetch_sub(1);
    if (waiting_) shared_.unlistWaiting(slot_);
    std::lock_guard lock(shared_.mutex);
    shared_.sessions.erase(slot_);
  }

  auto executor() { return stream_.get_executor(); }

  // On the strand: a notice may have settled the deferred answer this
  // session waits on; poll it now rather than at its interval.
  void wakeDeferred() {
    woken_ = true;
    poll_timer_.cancel();
  }

  void start() {
    {
      std::lock_guard lock(shared_.mutex);
      shared_.sessions.emplace(slot_, weak_from_this());
    }
    // A new connection has the pending header deadline from its accept, its
    // wait for the first byte included.
    stream_.expires_after(std::chrono::milliseconds(headerTimeoutMs()));
    net::dispatch(stream_.get_executor(), [self = shared_from_this()] { self->doReadHeader(); });
  }

  // Called on shutdown: an idle connection is closed now, a busy one after
  // its response is written.
  void shutdownIfIdle() {
    net::post(stream_.get_executor(), [self = shared_from_this()] {
      if (self->idle_) self->doClose();
    });
  }

  // Its slot went to a newer connection (ConnectionSlots::open).
  void evict() {
    net::post(stream_.get_executor(), [self = shared_from_this()] { self->doClose(); });
  }

 private:
  std::uint32_t headerTimeoutMs() const {
    const auto& l = shared_.limits;
    return pending_ ? std::min(l.header_timeout_ms, l.pending_header_timeout_ms)
                    : l.header_timeout_ms;
  }

  void authenticated() {
    if (!pending_) return;
    pending_ = false;
    shared_.slots.authenticate(slot_);
  }

  void doReadHeader() {
    if (shared_.stopping) return doClose();
    idle_ = true;
    shared_.slots.setWaiting(slot_, Clock::now());
    if (buffer_.size() > 0) return startHeader();  // a pipelined request is already here
    // Idle until the first byte, under the idle timeout (shorter the more
    // slots are taken); then the whole header must arrive within the header
    // deadline (slow clients are cut). The first request's deadline is set
    // at accept.
    if (!first_request_) {
      stream_.expires_after(std::chrono::milliseconds(idleTimeoutUnderLoadMs(
          shared_.limits.idle_timeout_ms, shared_.slots.live(), shared_.limits.max_connections)));
    }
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
    if (!first_request_) stream_.expires_after(std::chrono::milliseconds(headerTimeoutMs()));
    parseHeader();
  }

  // Feeds the buffered bytes to the parser until the header is complete,
  // reading more while it is not. The header block (request line, fields,
  // every CRLF) may be at most header_limit_bytes (431 past it): feedHeader.
  void parseHeader() {
    const auto feed =
        feedHeader(*parser_, buffer_, header_bytes_, shared_.limits.header_limit_bytes);
    if (feed.progress != HeaderProgress::kNeedMore) return onReadHeader(feed.ec);
    stream_.async_read_some(buffer_.prepare(4096),
                            [self = shared_from_this()](beast::error_code read_ec, std::size_t n) {
                              if (read_ec) return self->onReadHeader(read_ec);
                              self->buffer_.commit(n);
                              self->parseHeader();
                            });
  }

  void onReadHeader(beast::error_code ec) {
    idle_ = false;
    first_request_ = false;
    route_ = {};
    started_ = Clock::now();
    expect_continue_ = false;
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
    // Behind a trusted proxy the client is whom the proxy names, request by
    // request; its cap is checked now.
    if (behind_proxy_ && pending_) {
      const auto client = clientAddress(peer_, valuesOf(header, http::field::forwarded),
                                        valuesOf(header, "X-Forwarded-For"), shared_.trusted);
      if (!shared_.slots.moveTo(slot_, capKey(client))) {
        return sendError(503, "busy",
                         "too many connections without a token from " + client.substr(0, 64),
                         {{"Retry-After", "1"}});
      }
    }
    if (const auto expect = header.find(http::field::expect); expect != header.end()) {
      // RFC 9110 section 10.1.1: 100-continue is the only expectation.
      if (lowerCase(std::string_view(expect->value().data(), expect->value().size())) !=
          "100-continue") {
        return sendError(417, "expectation_failed", "Expect: only 100-continue is known");
      }
      expect_continue_ = header.version() >= 11;
    }
    const auto length = parser_->content_length();
    const bool has_body = length ? *length > 0 : parser_->chunked();
    if (!has_body && !expect_continue_) return startBody();
    // Who calls, and may they, before a byte of the body: a refused caller
    // never makes the server hold its body. The token lookup touches the
    // database, so it runs on the request pool.
    shared_.slots.setBusy(slot_, true);
    net::post(shared_.request_pool, [self = shared_from_this(), request = apiRequestOf(header)] {
      auto admission = self->shared_.service.admit(*request);
      net::post(self->stream_.get_executor(), [self, admission = std::move(admission)]() mutable {
        self->onAdmitted(std::move(admission));
      });
    });
  }

  void onAdmitted(api::Admission admission) {
    shared_.slots.setBusy(slot_, false);
    if (admission.authenticated) authenticated();
    if (admission.refusal) {
      keep_alive_ = false;
      linger_ = true;
      return sendResponse(std::move(*admission.refusal));
    }
    // The body's memory: string_body reserves a declared length at once.
    if (const auto length = parser_->content_length(); length && !reservation_.growTo(*length)) {
      return sendError(503, "busy",
                       "the server holds as many request bodies as it may; try again shortly",
                       {{"Retry-After", "1"}});
    }
    if (!expect_continue_) return startBody();
    auto interim = std::make_shared<http::response<http::empty_body>>(http::status::continue_, 11);
    interim_ = interim;
    stream_.expires_after(std::chrono::milliseconds(shared_.limits.send_timeout_ms));
    http::async_write(stream_, *interim,
                      [self = shared_from_this()](beast::error_code ec, std::size_t) {
                        self->interim_.reset();
                        if (ec) return self->doClose();
                        self->startBody();
                      });
  }

  void startBody() {
    stream_.expires_after(std::chrono::milliseconds(shared_.limits.body_timeout_ms));
    doReadBody();
  }

  void doReadBody() {
    if (parser_->is_done()) return onBodyDone();
    http::async_read_some(stream_, buffer_, *parser_,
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
    // A chunked body has no declared length: its share of the budget grows
    // ahead of it.
    const std::uint64_t held = parser_->get().body().capacity();
    if (parser_->chunked() && held > reservation_.bytes() &&
        !reservation_.growTo(held + kChunkedBudgetStepBytes)) {
      return sendError(503, "busy",
                       "the server holds as many request bodies as it may; try again shortly",
                       {{"Retry-After", "1"}});
    }
    doReadBody();
  }

  void onBodyDone() {
    stream_.expires_never();
    auto message = parser_->release();
    keep_alive_ = message.keep_alive();
    http11_ = message.version() >= 11;
    head_ = message.method() == http::verb::head;
    const auto accept_encoding = message[http::field::accept_encoding];
    accepts_gzip_ = acceptsGzip({accept_encoding.data(), accept_encoding.size()});
    auto request = apiRequestOf(message.base());
    request->body = std::move(message.body());
    // The body's share of the budget goes back once the request (and so its
    // body) is gone.
    auto reservation = std::make_shared<BudgetShare>(std::move(reservation_));
    reservation_ = BudgetShare(shared_.bodies);
    shared_.slots.setBusy(slot_, true);
    // The api may touch the database: it runs on the request pool, and the
    // answer comes back to this connection's strand.
    // Before the handler reads: a notice from now on makes a deferred
    // answer look again at once.
    notices_seen_ = shared_.notices.load();
    net::post(shared_.request_pool, [self = shared_from_this(), request, reservation]() mutable {
      api::Response response = self->shared_.service.handle(*request);
      request.reset();
      reservation.reset();
      net::post(self->stream_.get_executor(), [self, response = std::move(response)]() mutable {
        self->answer(std::move(response));
      });
    });
  }

  // On the strand: send a response, or keep polling a deferred one.
  void answer(api::Response response) {
    if (response.authenticated) authenticated();
    // The polls' answers come from the same route as the first one.
    if (!response.route.empty()) route_ = response.route;
    if (!response.deferred) {
      if (waiting_) {
        waiting_ = false;
        shared_.unlistWaiting(slot_);
      }
      shared_.slots.setBusy(slot_, false);
      return sendResponse(std::move(response));
    }
    auto deferred = std::move(response.deferred);
    // A notice since the handler began to read, before this session was
    // listed (any notice: its topic was not known yet), or one for its topic
    // since the last poll began: look again now. The database decides; the
    // notice only says when to ask it.
    bool look_now = woken_;
    if (!waiting_ && !deferred->topic.empty()) {
      waiting_ = true;
      shared_.listWaiting(slot_, weak_from_this(), deferred->topic);
      look_now = look_now || shared_.notices.load() != notices_seen_;
    }
    // Never past the deadline, whatever the interval.
    poll_timer_.expires_at(
        look_now ? Clock::now() : std::min(Clock::now() + deferred->interval, deferred->deadline));
    poll_timer_.async_wait([self = shared_from_this(), deferred](beast::error_code) {
      self->woken_ = false;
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

  void sendError(int status, std::string_view title, const std::string& detail,
                 std::vector<std::pair<std::string, std::string>> headers = {}) {
    keep_alive_ = false;
    linger_ = true;
    auto response = api::problem(status, title, detail);
    for (auto& h : headers) response.headers.push_back(std::move(h));
    sendResponse(std::move(response));
  }

  void sendResponse(api::Response response) {
    // The body is not read any further: what it held goes back now.
    reservation_.release();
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
    if (response.stream) return sendStreamed(std::move(response.stream), res, keep);
    res->body() = std::move(response.body);
    if (gzipsMediaType(response.content_type)) {
      res->set(http::field::vary, "Accept-Encoding");
      if (accepts_gzip_ && response.status >= 200 && response.status < 300 &&
          res->body().size() >= kMinGzipBytes) {
        if (auto packed = gzipBytes(res->body())) {
          res->body() = std::move(*packed);
          res->set(http::field::content_encoding, "gzip");
          // Another representation of the same content: the tag goes weak
          // (content_coding.hpp), and If-None-Match compares weakly.
          if (const auto tag = (*res)[http::field::etag]; !tag.empty() && !tag.starts_with("W/"))
            res->set(http::field::etag, "W/" + std::string(tag));
        }
      }
    }
    accepts_gzip_ = false;
    res->prepare_payload();
    if (head_) res->body().clear();  // Content-Length stays that of GET
    // A client without a token that never reads would hold its answer
    // until the send deadline: the big answers to pending connections share
    // one budget, so a crowd of them cannot hold the process's memory.
    if (pending_ && res->body().size() > kSmallAnswerBytes &&
        !output_share_.growTo(res->body().size())) {
      return sendPendingBusy();
    }
    bytes_ = res->body().size();
    response_ = res;
    serializer_.emplace(*res);
    sent_in_step_ = 0;
    stream_.expires_after(std::chrono::milliseconds(shared_.limits.send_timeout_ms));
    doWrite(keep);
  }

  // A client without a token whose answer would pass the budget that such
  // answers share: a 503 instead, and the connection closed after it.
  void sendPendingBusy() {
    keep_alive_ = false;
    linger_ = true;
    auto busy = api::problem(
        503, "busy",
        "the server holds as many answers to clients without a token as it may; try again "
        "shortly, or send a token");
    busy.headers.emplace_back("Retry-After", "1");
    sendResponse(std::move(busy));
  }

  // An answer whose body comes in pieces (api::BodyStream): the header,
  // then each piece as an HTTP/1.1 chunk once it is made (on the request
  // pool, as answers are), then the last chunk; an HTTP/1.0 client gets the
  // pieces as they are, and the closed connection ends the body. One piece
  // is held at a time, so a big answer costs a piece of memory, not its
  // size.
  void sendStreamed(std::shared_ptr<api::BodyStream> body,
                    const std::shared_ptr<http::response<http::string_body>>& fields, bool keep) {
    auto res = std::make_shared<http::response<http::empty_body>>();
    res->base() = fields->base();
    if (http11_) {
      res->chunked(true);
    } else {
      keep = false;
      res->keep_alive(false);
    }
    if (pending_ && !output_share_.growTo(2 * api::kBodyPieceBytes)) {
      return sendPendingBusy();
    }
    bytes_ = 0;
    body_stream_ = std::move(body);
    response_ = res;
    header_serializer_.emplace(*res);
    sent_in_step_ = 0;
    stream_.expires_after(std::chrono::milliseconds(shared_.limits.send_timeout_ms));
    http::async_write_header(stream_, *header_serializer_,
                             [self = shared_from_this(), keep](beast::error_code ec, std::size_t) {
                               if (ec) return self->onWrite(keep, ec);
                               if (self->head_) return self->onWrite(keep, {});
                               self->makePiece(keep);
                             });
  }

  // The next piece, made on the request pool; then written on the strand.
  void makePiece(bool keep) {
    net::post(shared_.request_pool, [self = shared_from_this(), keep] {
      bool more = false, failed = false;
      try {
        more = self->body_stream_->next(self->piece_);
      } catch (const std::exception&) {
        failed = true;  // the client sees a body cut short, not a complete one
      }
      net::post(self->stream_.get_executor(), [self, keep, more, failed] {
        if (failed) {
          self->status_ = 500;
          return self->onWrite(false, net::error::operation_aborted);
        }
        self->writePiece(keep, more);
      });
    });
  }

  void writePiece(bool keep, bool more) {
    auto done = [self = shared_from_this(), keep, more](beast::error_code ec, std::size_t n) {
      if (ec) return self->onWrite(keep, ec);
      if (!more) return self->onWrite(keep, {});
      self->sent_in_step_ += n;
      if (self->sent_in_step_ >= kSendStepBytes) {
        self->sent_in_step_ = 0;
        self->stream_.expires_after(
            std::chrono::milliseconds(self->shared_.limits.send_timeout_ms));
      }
      self->makePiece(keep);
    };
    bytes_ += piece_.size();
    if (!http11_) {
      if (!more) return done({}, 0);
      return net::async_write(stream_, net::buffer(piece_), std::move(done));
    }
    if (!more) return net::async_write(stream_, http::make_chunk_last(), std::move(done));
    net::async_write(stream_, http::make_chunk(net::buffer(piece_)), std::move(done));
  }

  void doWrite(bool keep) {
    http::async_write_some(stream_, *serializer_,
                           [self = shared_from_this(), keep](beast::error_code ec, std::size_t n) {
                             if (ec) return self->onWrite(keep, ec);
                             self->sent_in_step_ += n;
                             if (self->sent_in_step_ >= kSendStepBytes) {
                               self->sent_in_step_ = 0;
                               self->stream_.expires_after(
                                   std::chrono::milliseconds(self->shared_.limits.send_timeout_ms));
                             }
                             if (self->serializer_->is_done()) return self->onWrite(keep, {});
                             self->doWrite(keep);
                           });
  }

  void onWrite(bool keep, beast::error_code ec) {
    if (shared_.log) {
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - started_).count();
      shared_.log({method_, path_, std::string(route_), status_, bytes_, ms, remote_});
    }
    serializer_.reset();
    header_serializer_.reset();
    body_stream_.reset();
    piece_ = {};
    response_.reset();
    output_share_.release();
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
  const ConnectionSlots::Id slot_;
  const std::string peer_;   // the peer's address, without the port
  const bool behind_proxy_;  // the peer is a trusted proxy (HttpServerConfig::trusted_proxies)
  std::optional<http::request_parser<http::string_body>> parser_;
  BudgetShare reservation_;   // the body being read's share of the budget
  BudgetShare output_share_;  // a pending connection's answer's share of its budget
  std::shared_ptr<void> response_;
  std::shared_ptr<void> interim_;  // a 100 Continue being written
  std::optional<http::response_serializer<http::string_body>> serializer_;
  std::optional<http::response_serializer<http::empty_body>> header_serializer_;  // streamed
  std::shared_ptr<api::BodyStream> body_stream_;  // a streamed answer's body
  std::string piece_;                             // its piece being made or written
  std::uint64_t sent_in_step_ = 0;  // bytes of the answer written under the current deadline
  std::string remote_;
  std::string method_;
  std::string path_;
  std::string_view route_;  // static storage (the api's route table)
  int status_ = 0;
  std::size_t bytes_ = 0;
  std::uint64_t header_bytes_ = 0;  // of the header being read, as parsed so far
  bool keep_alive_ = false;
  bool head_ = false;
  bool http11_ = true;         // the request's version takes a chunked answer
  bool accepts_gzip_ = false;  // the request's Accept-Encoding takes gzip
  bool idle_ = false;
  bool linger_ = false;             // the answer was an error: half-close, drain, then close
  bool pending_ = true;             // no request of it has carried a valid token yet
  bool first_request_ = true;       // its first request's header is still to come
  bool expect_continue_ = false;    // the request waits for 100 Continue before its body
  bool waiting_ = false;            // listed in shared_.waiting (a deferred answer's topic)
  bool woken_ = false;              // a notice for that topic came since its last poll began
  std::uint64_t notices_seen_ = 0;  // shared_.notices when the handler began to read
  Clock::time_point started_ = Clock::now();
};

}  // namespace

struct HttpServer::Impl {
  Impl(HttpServerConfig c, const api::Service& service, AccessLog log)
      : config(std::move(c)),
        ioc(config.io_threads),
        request_pool(static_cast<std::size_t>(config.request_threads)),
        acceptor(net::make_strand(ioc)),
        accept_pause(acceptor.get_executor()),
        signals(ioc, SIGINT, SIGTERM),
        shared(service, config, request_pool, std::move(log)) {}

  void doAccept() {
    acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
      if (ec) {
        if (ec == net::error::operation_aborted || !acceptor.is_open()) return;
        // E.g. EMFILE: the others are served on; accepting again at once
        // would fail again at once, so pause (the connection waits in the
        // backlog meanwhile).
        accept_pause.expires_after(std::chrono::milliseconds(50));
        return accept_pause.async_wait([this](beast::error_code) { doAccept(); });
      }
      admit(std::move(socket));
      doAccept();
    });
  }

  // Gives the new connection a slot (evicting others for it) or closes it.
  void admit(tcp::socket socket) {
    beast::error_code ec;
    const auto ep = socket.remote_endpoint(ec);
    if (ec) return;  // gone already
    const std::string peer = peerAddress(ep);
    // A trusted proxy's connections are counted by the client each request
    // names, once its header is read.
    const bool proxy = inNetworks(peer, shared.trusted);
    auto opened = shared.slots.open(proxy ? std::string() : capKey(peer), Clock::now());
    if (metrics) {
      for (std::size_t i = 0; i < opened.evicted.size(); ++i) metrics->countConnection("evicted");
      metrics->countConnection(opened.id ? "accepted"
                               : opened.refusal == ConnectionSlots::Refusal::kAddress
                                   ? "refused_address"
                                   : "refused_full");
    }
    for (const auto victim : opened.evicted) {
      std::shared_ptr<Session> session;
      {
        std::lock_guard lock(shared.mutex);
        const auto it = shared.sessions.find(victim);
        if (it != shared.sessions.end()) session = it->second.lock();
      }
      if (session) session->evict();
    }
    if (!opened.id) {
      socket.close(ec);
      return;
    }
    shared.connections.fetch_add(1);
    std::make_shared<Session>(std::move(socket), shared, *opened.id, peer)->start();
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

  // Wakes the long polls `notice` may settle, on their strands.
  void wake(std::string_view notice) {
    shared.notices.fetch_add(1);
    std::vector<std::shared_ptr<Session>> woken;
    {
      std::lock_guard lock(shared.wait_mutex);
      for (auto& [slot, entry] : shared.waiting) {
        if (!storage::noticeCovers(notice, entry.second)) continue;
        if (auto s = entry.first.lock()) woken.push_back(std::move(s));
      }
    }
    if (metrics && !woken.empty()) metrics->countWakeups(woken.size());
    for (auto& s : woken) net::post(s->executor(), [s] { s->wakeDeferred(); });
  }

  HttpServerConfig config;
  net::io_context ioc;
  net::thread_pool request_pool;
  tcp::acceptor acceptor;
  net::steady_timer accept_pause;  // after a failed accept (out of file descriptors)
  net::signal_set signals;
  Shared shared;
  api::Metrics* metrics = nullptr;
};

Status checkConfig(const HttpServerConfig& config) {
  const auto& l = config.limits;
  if (l.max_connections == 0) return Error::invalid("max_connections", "must be at least 1");
  // Past the slots above them these limits change nothing (effectiveSlots):
  // only zero, which would refuse every connection, is an error.
  if (l.max_pending_connections == 0)
    return Error::invalid("max_pending_connections", "must be at least 1");
  if (l.max_connections_per_address == 0)
    return Error::invalid("max_connections_per_address", "must be at least 1");
  if (l.body_budget_bytes < l.body_limit_bytes) {
    return Error::invalid("body_budget_bytes", "must hold one body of --body-limit-bytes (" +
                                                   std::to_string(l.body_limit_bytes) + "), not " +
                                                   std::to_string(l.body_budget_bytes));
  }
  if (l.send_buffer_bytes < 4096 || l.send_buffer_bytes > (1u << 30))
    return Error::invalid("send_buffer_bytes", "must be 4096..1073741824");
  for (const auto& cidr : config.trusted_proxies) {
    if (auto c = parseCidr(cidr); !c.ok()) return c.error();
  }
  return {};
}

HttpServer::HttpServer(HttpServerConfig config, const api::Service& service, AccessLog log,
                       api::Metrics* metrics)
    : impl_(std::make_unique<Impl>(std::move(config), service, std::move(log))) {
  impl_->metrics = metrics;
  impl_->shared.metrics = metrics;
}

HttpServer::~HttpServer() = default;

Result<std::uint16_t> HttpServer::start() {
  TA_RETURN_IF_ERROR(checkConfig(impl_->config));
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

void HttpServer::wake(std::string_view notice) {
  impl_->wake(notice);
}

std::size_t HttpServer::waitingPolls() const {
  return impl_->shared.waitingPolls();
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
