#pragma once
// A TCP proxy on a loopback port chosen by the kernel (port 0) that the test
// itself runs, between a client under test and a server: it forwards bytes
// both ways, and on the test's word plays a bad link: connections accepted
// and closed at once (the link is down), cut after so many bytes from the
// client (a link lost mid-body), or answered by the proxy itself once the
// request's header is in (a busy server's 503 before the body). Integration
// tests only.

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "support/loopback.hpp"

namespace ta::test {

class TcpProxy {
 public:
  explicit TcpProxy(unsigned short upstream_port) : upstream_(upstream_port) {
    const LoopbackListener listener = listenOnLoopback("proxy");
    listen_fd_ = listener.fd;
    port_ = listener.port;
    acceptor_ = std::thread([this] { acceptLoop(); });
  }

  ~TcpProxy() {
    stop_ = true;
    acceptor_.join();
    std::lock_guard lock(mu_);
    for (auto& t : links_) t.join();
    close(listen_fd_);
  }
  TcpProxy(const TcpProxy&) = delete;
  TcpProxy& operator=(const TcpProxy&) = delete;

  unsigned short port() const { return port_; }
  // Where new connections go (a restarted server has a new port).
  void setUpstream(unsigned short port) { upstream_ = port; }
  // The next `count` connections are cut once `bytes` bytes from the client
  // have gone through.
  void cutNext(int count, std::size_t bytes) {
    cut_bytes_ = bytes;
    cuts_left_ = count;
  }
  // While down, a connection is accepted and closed before a byte goes through.
  void setDown(bool down) { down_ = down; }
  // The next connections are answered with these bytes (one a connection,
  // in order) once their request header has come, then closed.
  void answerNext(std::vector<std::string> responses) {
    std::lock_guard lock(mu_);
    answers_ = std::move(responses);
  }

  int connections() const { return connections_; }
  // When each connection was accepted, in order.
  std::vector<std::chrono::steady_clock::time_point> acceptedAt() {
    std::lock_guard lock(mu_);
    return accepted_at_;
  }
  int cuts() const { return cuts_; }

 private:
  void acceptLoop() {
    while (!stop_) {
      const int client = acceptSoon(listen_fd_);
      if (client < 0) continue;
      ++connections_;
      std::lock_guard lock(mu_);
      accepted_at_.push_back(std::chrono::steady_clock::now());
      if (!answers_.empty()) {
        std::string response = std::move(answers_.front());
        answers_.erase(answers_.begin());
        links_.emplace_back([this, client, response] { answer(client, response); });
        continue;
      }
      if (down_) {
        close(client);
        continue;
      }
      std::size_t limit = 0;  // 0: no cut
      if (cuts_left_ > 0) {
        --cuts_left_;
        limit = cut_bytes_;
      }
      links_.emplace_back([this, client, limit] { relay(client, limit); });
    }
  }

  static bool writeAll(int fd, const char* data, std::size_t n) {
    while (n > 0) {
      const ssize_t w = send(fd, data, n, MSG_NOSIGNAL);
      if (w <= 0) return false;
      data += w;
      n -= static_cast<std::size_t>(w);
    }
    return true;
  }

  // Reads the request's header (the client waits for 100 Continue before
  // its body), answers `response` and closes.
  void answer(int client, const std::string& response) {
    std::string header;
    char buf[4096];
    while (!stop_ && header.find("\r\n\r\n") == std::string::npos) {
      pollfd p{client, POLLIN, 0};
      if (poll(&p, 1, 20) <= 0) continue;
      const ssize_t n = recv(client, buf, sizeof buf, 0);
      if (n <= 0) break;
      header.append(buf, static_cast<std::size_t>(n));
    }
    writeAll(client, response.data(), response.size());
    shutdown(client, SHUT_WR);
    close(client);
  }

  // Both ways until either side closes, the cut, or the proxy stops.
  void relay(int client, std::size_t limit) {
    const int server = connectToLoopback(upstream_);
    if (server < 0) {
      close(client);  // the server is down: the client sees the link drop
      return;
    }
    std::size_t from_client = 0;
    char buf[16384];
    bool open = true;
    while (open && !stop_) {
      pollfd p[2] = {{client, POLLIN, 0}, {server, POLLIN, 0}};
      if (poll(p, 2, 20) <= 0) continue;
      for (int i = 0; i < 2 && open; ++i) {
        if (!(p[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
        const int from = i == 0 ? client : server, to = i == 0 ? server : client;
        const ssize_t n = recv(from, buf, sizeof buf, 0);
        if (n <= 0) {
          open = false;
          break;
        }
        std::size_t len = static_cast<std::size_t>(n);
        if (i == 0 && limit > 0 && from_client + len >= limit) {
          writeAll(to, buf, limit - from_client);
          ++cuts_;
          open = false;
          break;
        }
        if (i == 0) from_client += len;
        open = writeAll(to, buf, len);
      }
    }
    close(server);
    close(client);
  }

  int listen_fd_ = -1;
  unsigned short port_ = 0;
  std::atomic<unsigned short> upstream_;
  std::atomic<bool> stop_{false}, down_{false};
  std::atomic<int> cuts_left_{0}, connections_{0}, cuts_{0};
  std::atomic<std::size_t> cut_bytes_{0};
  std::mutex mu_;
  std::vector<std::thread> links_;
  std::vector<std::string> answers_;
  std::vector<std::chrono::steady_clock::time_point> accepted_at_;
  std::thread acceptor_;  // last: started once the rest is set up
};

}  // namespace ta::test
