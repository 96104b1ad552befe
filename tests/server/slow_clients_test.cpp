// The slow-client test of issue 20: hundreds of connections from
// 127.0.0.2-127.0.0.9 that idle, send half a header, trickle a body or never
// read their answers, while a lawful client on 127.0.0.1 sends a health
// check and an authenticated query every 50 ms. Every lawful request must be
// answered without error within 2 s. (The p99 is measured in bench/.)
#include <fcntl.h>
#include <poll.h>

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "support/atlasd_process.hpp"
#include "support/raw_socket.hpp"
#include "support/temp_dir.hpp"
#include "support/tokens.hpp"

namespace {

using namespace std::chrono_literals;
using SwarmClock = std::chrono::steady_clock;

enum class Hoarder { kIdle, kPartialHeader, kSlowBody, kSlowPublicBody, kNonReading };

// One hostile connection, reopened a while after the server closes it.
struct Attacker {
  Hoarder kind = Hoarder::kIdle;
  std::string source;
  std::optional<ta::test::RawSocket> socket;
  SwarmClock::time_point next_action{};  // reconnect or trickle a byte
};

std::string openingOf(Hoarder kind) {
  switch (kind) {
    case Hoarder::kIdle:
      return {};
    case Hoarder::kPartialHeader:
      return "GET /healthz HTTP/1.1\r\nHost: a\r\nX-Slow: ";
    case Hoarder::kSlowBody:  // no token: refused from the header
      return "POST /v1/elevation HTTP/1.1\r\nHost: a\r\nContent-Type: application/json\r\n"
             "Content-Length: 1000000\r\n\r\n{";
    case Hoarder::kSlowPublicBody:  // a public route: admitted, its body read slowly
      return "GET /healthz HTTP/1.1\r\nHost: a\r\nContent-Length: 1000000\r\n\r\n";
    case Hoarder::kNonReading: {
      std::string many;
      for (int i = 0; i < 64; ++i) many += "GET /openapi.json HTTP/1.1\r\nHost: a\r\n\r\n";
      return many;
    }
  }
  return {};
}

// Keeps `attackers` connected from their own thread until `stop`; counts
// how often the server closed one of them and the most held at once.
struct Swarm {
  std::vector<Attacker> attackers;
  std::atomic<bool> stop{false};
  std::atomic<int> closed_by_server{0};
  std::atomic<int> refused_connects{0};
  std::atomic<int> most_open{0};

  void run(unsigned short port) {
    while (!stop) {
      const auto now = SwarmClock::now();
      std::vector<pollfd> fds;
      std::vector<Attacker*> owners;
      int open = 0;
      for (auto& a : attackers) {
        if (!a.socket && now >= a.next_action) connect(a, port, now);
        if (!a.socket) continue;
        ++open;
        if (a.kind != Hoarder::kIdle && a.kind != Hoarder::kNonReading && now >= a.next_action) {
          // One more byte of the header or the body, every half second.
          a.socket->send("x");
          a.next_action = now + 500ms;
        }
        // Non-readers are watched for the close only (POLLRDHUP), never read.
        fds.push_back(
            {a.socket->fd(),
             static_cast<short>(a.kind == Hoarder::kNonReading ? POLLRDHUP : POLLIN | POLLRDHUP),
             0});
        owners.push_back(&a);
      }
      most_open = std::max(most_open.load(), open);
      if (fds.empty()) {
        std::this_thread::sleep_for(10ms);
        continue;
      }
      ::poll(fds.data(), fds.size(), 10);
      for (std::size_t i = 0; i < fds.size(); ++i) {
        const short ev = fds[i].revents;
        if (ev == 0) continue;
        Attacker& a = *owners[i];
        bool closed = (ev & (POLLRDHUP | POLLHUP | POLLERR)) != 0;
        if (!closed && (ev & POLLIN)) a.socket->receive(0ms, closed);  // drop what came
        if (closed) {
          ++closed_by_server;
          a.socket.reset();
          a.next_action = SwarmClock::now() + 250ms;
        }
      }
    }
  }

  void connect(Attacker& a, unsigned short port, SwarmClock::time_point now) {
    try {
      a.socket.emplace(a.source, port, a.kind == Hoarder::kNonReading ? 2048 : 0);
      const std::string opening = openingOf(a.kind);
      if (!opening.empty()) {
        // Non-blocking from here: a non-reader's pipelined requests fill
        // the window and the rest is dropped.
        ::fcntl(a.socket->fd(), F_SETFL, ::fcntl(a.socket->fd(), F_GETFL) | O_NONBLOCK);
        ::send(a.socket->fd(), opening.data(), opening.size(), MSG_NOSIGNAL);
      }
      a.next_action = now + 500ms;
    } catch (const std::exception&) {
      ++refused_connects;
      a.socket.reset();
      a.next_action = now + 250ms;
    }
  }
};

struct LawfulAnswer {
  int status = 0;
  bool closed = false;
};

// The next answer on `socket` within 2 s: its status, its body read whole.
LawfulAnswer lawfulAnswer(ta::test::RawSocket& socket) {
  const auto deadline = SwarmClock::now() + 2s;
  std::string text;
  LawfulAnswer out;
  std::size_t end = std::string::npos;
  std::size_t length = 0;
  while (true) {
    if (end == std::string::npos) {
      end = text.find("\r\n\r\n");
      if (end != std::string::npos) {
        out.status = std::stoi(text.substr(9, 3));
        const auto at = text.find("Content-Length: ");
        if (at != std::string::npos && at < end) length = std::stoul(text.substr(at + 16));
      }
    }
    if (end != std::string::npos && text.size() >= end + 4 + length) return out;
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - SwarmClock::now());
    if (left.count() <= 0) {
      out.status = 0;  // not answered in time
      return out;
    }
    bool closed = false;
    text += socket.receive(left, closed);
    if (closed) {
      out.closed = true;
      if (end == std::string::npos || text.size() < end + 4 + length) out.status = 0;
      return out;
    }
  }
}

}  // namespace

TEST_CASE(
    "hundreds of idle, half-sent, slow-body and non-reading connections do not keep a lawful "
    "client from an answer within 2 s") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "atlas.db").string();
  const std::string ops = ta::test::addToken(db, "ops", ta::storage::Role::kOperator);
  // The default limits: they are the ones that must hold.
  ta::test::AtlasdProcess server(ta::test::kAtlasd, db);

  Swarm swarm;
  constexpr Hoarder kKinds[] = {Hoarder::kIdle, Hoarder::kPartialHeader, Hoarder::kSlowBody,
                                Hoarder::kSlowPublicBody, Hoarder::kNonReading};
  for (int address = 2; address <= 9; ++address) {
    for (int i = 0; i < 40; ++i) {
      Attacker a;
      a.kind = kKinds[i % 5];
      a.source = "127.0.0." + std::to_string(address);
      swarm.attackers.push_back(std::move(a));
    }
  }
  std::thread attack([&] { swarm.run(server.port()); });
  std::this_thread::sleep_for(1500ms);  // let the swarm take what it can

  int requests = 0;
  std::vector<std::string> failures;
  std::optional<ta::test::RawSocket> authenticated;
  int authenticated_reconnects = -1;  // the first connect is not a reconnect
  SwarmClock::duration worst{};       // of a health check and a query together
  const auto end = SwarmClock::now() + 10s;
  auto next = SwarmClock::now();
  while (SwarmClock::now() < end) {
    std::this_thread::sleep_until(next);
    next += 50ms;
    const auto started = SwarmClock::now();
    {
      // The health check: a new connection each time, as a monitor makes.
      try {
        ta::test::RawSocket health("127.0.0.1", server.port());
        health.send("GET /healthz HTTP/1.1\r\nHost: a\r\nConnection: close\r\n\r\n");
        const auto answer = lawfulAnswer(health);
        if (answer.status != 200)
          failures.push_back("health check " + std::to_string(requests) + ": status " +
                             std::to_string(answer.status));
      } catch (const std::exception& e) {
        failures.push_back(std::string("health check: ") + e.what());
      }
      ++requests;
    }
    {
      // The query: one keep-alive connection with a token.
      try {
        if (!authenticated) {
          authenticated.emplace("127.0.0.1", server.port());
          ++authenticated_reconnects;
        }
        authenticated->send("GET /v1/atlas HTTP/1.1\r\nHost: a\r\nAuthorization: Bearer " + ops +
                            "\r\n\r\n");
        const auto answer = lawfulAnswer(*authenticated);
        if (answer.status != 200)
          failures.push_back("query " + std::to_string(requests) + ": status " +
                             std::to_string(answer.status));
        if (answer.closed || answer.status != 200) authenticated.reset();
      } catch (const std::exception& e) {
        failures.push_back(std::string("query: ") + e.what());
        authenticated.reset();
      }
      ++requests;
    }
    const auto took = SwarmClock::now() - started;
    worst = std::max(worst, took);
    if (took > 4s) failures.push_back("a health check and a query took over 4 s together");
  }
  swarm.stop = true;
  attack.join();

  const double worst_ms = std::chrono::duration<double, std::milli>(worst).count();
  INFO("lawful requests: " << requests << ", the slowest pair in " << worst_ms
                           << " ms; hostile connections held at most " << swarm.most_open
                           << ", closed by the server " << swarm.closed_by_server
                           << " times, connects refused " << swarm.refused_connects);
  for (const auto& f : failures) UNSCOPED_INFO(f);
  CHECK(failures.empty());
  CHECK(requests >= 100);
  // The server kept its one authenticated connection throughout.
  CHECK(authenticated_reconnects == 0);
  // The attack was one: more connections than the default slots, and the
  // server had to close many.
  CHECK(swarm.most_open >= 256);
  CHECK(swarm.closed_by_server > 100);
}
