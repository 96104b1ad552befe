#include "ta/storage/change_feed.hpp"

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <thread>
#include <utility>

#include "atlas_access.hpp"
#include "pg_database.hpp"

namespace ta::storage {

namespace {

// The channel schema/pg/0015's triggers notify.
constexpr const char* kChannel = "ta_atlas";

}  // namespace

bool noticeCovers(std::string_view notice, std::string_view topic) {
  if (notice == kAnyChange || notice == topic) return true;
  return notice.size() > topic.size() && notice.compare(0, topic.size(), topic) == 0 &&
         notice[topic.size()] == ':';
}

std::string submapNotice(SubmapId id) {
  return "submaps:" + std::to_string(id.value);
}

struct ChangeFeed::Impl {
  Listener listener;
  ChangeFeedOptions options;
  std::atomic<std::uint64_t> heard{0};
  std::atomic<std::uint64_t> reconnects{0};

  // SQLite: the atlas's hub and our subscription to it.
  std::shared_ptr<NoticeHub> hub;
  std::uint64_t subscription = 0;

  // PostgreSQL: the listening connection's thread, stopped through a pipe
  // it polls beside the connection's socket.
  std::string url;
  std::unique_ptr<pg::Database> conn;
  int stop_pipe[2] = {-1, -1};
  std::thread thread;

  ~Impl() {
    if (hub) hub->unsubscribe(subscription);
    if (thread.joinable()) {
      const char byte = 1;
      static_cast<void>(::write(stop_pipe[1], &byte, 1));
      thread.join();
    }
    for (const int fd : stop_pipe) {
      if (fd >= 0) ::close(fd);
    }
  }

  void tell(std::string_view notice) {
    heard.fetch_add(1, std::memory_order_relaxed);
    listener(notice);
  }

  // A connection that LISTENs, or its error.
  Result<std::unique_ptr<pg::Database>> connect() const {
    TA_ASSIGN_OR_RETURN(auto db, pg::Database::open(url, Database::Mode::kReadWrite));
    TA_RETURN_IF_ERROR(db->exec(std::string("SET application_name = '") +
                                    std::string(kChangeFeedApplication) + "'; LISTEN " + kChannel,
                                "change feed"));
    return db;
  }

  // Waits for the socket (or the stop pipe) up to `timeout`: true when
  // stopped.
  bool wait(int socket, std::chrono::milliseconds timeout, bool* readable) const {
    pollfd fds[2] = {{stop_pipe[0], POLLIN, 0}, {socket, POLLIN, 0}};
    const int n = ::poll(fds, socket >= 0 ? 2 : 1, static_cast<int>(timeout.count()));
    if (n > 0 && (fds[0].revents & POLLIN) != 0) return true;
    *readable = n > 0 && socket >= 0 && fds[1].revents != 0;
    return false;
  }

  // Tells what the connection has received; false when it is lost.
  bool drain() {
    PGconn* c = conn->handle();
    if (PQconsumeInput(c) == 0) return false;
    while (PGnotify* n = PQnotifies(c)) {
      tell(n->extra);
      PQfreemem(n);
    }
    return PQstatus(c) == CONNECTION_OK;
  }

  // A round trip on a connection that has been silent: false when lost.
  bool check() {
    PGresult* r = PQexec(conn->handle(), "SELECT 1");
    const bool ok = r != nullptr && PQresultStatus(r) == PGRES_TUPLES_OK;
    PQclear(r);
    return ok && drain();
  }

  void run() {
    auto backoff = options.first_backoff;
    while (true) {
      if (!conn) {
        auto made = connect();
        if (!made.ok()) {
          bool readable = false;
          if (wait(-1, backoff, &readable)) return;
          backoff = std::min(backoff * 2, options.max_backoff);
          continue;
        }
        conn = std::move(made).value();
        backoff = options.first_backoff;
        reconnects.fetch_add(1, std::memory_order_relaxed);
        // What was committed while no connection listened is unknown.
        tell(kAnyChange);
      }
      bool readable = false;
      if (wait(PQsocket(conn->handle()), options.idle_check, &readable)) return;
      if (!(readable ? drain() : check())) conn.reset();
    }
  }
};

ChangeFeed::ChangeFeed(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ChangeFeed::~ChangeFeed() = default;

std::uint64_t ChangeFeed::heard() const {
  return impl_->heard.load();
}
std::uint64_t ChangeFeed::reconnects() const {
  return impl_->reconnects.load();
}

Result<std::unique_ptr<ChangeFeed>> ChangeFeed::start(Atlas& atlas, Listener listener,
                                                      ChangeFeedOptions options) {
  Atlas::Impl& a = AtlasAccess::impl(atlas);
  auto impl = std::make_unique<Impl>();
  impl->listener = std::move(listener);
  impl->options = options;
  if (a.dialect == Dialect::kSqlite) {
    if (a.read_only) {
      return Error::invalid("atlas", "a read-only atlas commits nothing to listen to");
    }
    impl->hub = a.notices;
    Impl* raw = impl.get();
    impl->subscription = impl->hub->subscribe([raw](std::string_view n) { raw->tell(n); });
    return std::unique_ptr<ChangeFeed>(new ChangeFeed(std::move(impl)));
  }
  impl->url = a.path;
  // The first connection is made here, so a feed that cannot listen fails
  // the start rather than hearing nothing.
  TA_ASSIGN_OR_RETURN(impl->conn, impl->connect());
  if (::pipe2(impl->stop_pipe, O_CLOEXEC | O_NONBLOCK) != 0) {
    return Error::io("change feed", "cannot make a pipe");
  }
  Impl* raw = impl.get();
  impl->thread = std::thread([raw] { raw->run(); });
  return std::unique_ptr<ChangeFeed>(new ChangeFeed(std::move(impl)));
}

}  // namespace ta::storage
