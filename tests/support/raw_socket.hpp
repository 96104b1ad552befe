#pragma once
// A plain TCP client socket for tests of hostile clients: bound to a chosen
// loopback source address (127.0.0.x all reach lo on Linux, so one host can
// play many clients), with its receive buffer set before connecting, and
// reads that give up after a timeout instead of hanging the test.

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <string>
#include <utility>

namespace ta::test {

class RawSocket {
 public:
  // Connects from `source` (an IPv4 address, port chosen by the kernel) to
  // 127.0.0.1:port; `receive_buffer_bytes` > 0 shrinks SO_RCVBUF first.
  // Throws if the connection cannot be made.
  RawSocket(const std::string& source, unsigned short port, int receive_buffer_bytes = 0) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error("socket failed");
    if (receive_buffer_bytes > 0)
      ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer_bytes, sizeof receive_buffer_bytes);
    sockaddr_in from{};
    from.sin_family = AF_INET;
    ::inet_pton(AF_INET, source.c_str(), &from.sin_addr);
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&from), sizeof from) != 0) {
      ::close(fd_);
      throw std::runtime_error("bind to " + source + " failed: " + std::strerror(errno));
    }
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(port);
    ::inet_pton(AF_INET, "127.0.0.1", &to.sin_addr);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&to), sizeof to) != 0) {
      ::close(fd_);
      throw std::runtime_error(std::string("connect failed: ") + std::strerror(errno));
    }
  }
  ~RawSocket() {
    if (fd_ >= 0) ::close(fd_);
  }
  RawSocket(RawSocket&& o) noexcept : fd_(std::exchange(o.fd_, -1)) {}
  RawSocket& operator=(RawSocket&& o) noexcept {
    if (this != &o) {
      if (fd_ >= 0) ::close(fd_);
      fd_ = std::exchange(o.fd_, -1);
    }
    return *this;
  }

  int fd() const { return fd_; }

  // Writes all of `bytes`; false when the peer is gone.
  bool send(const std::string& bytes) {
    std::size_t done = 0;
    while (done < bytes.size()) {
      const auto n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
      if (n <= 0) return false;
      done += static_cast<std::size_t>(n);
    }
    return true;
  }

  // What arrives within `timeout` (at most `max_bytes`): empty with
  // `closed` set when the peer closed (EOF or reset), empty otherwise when
  // nothing came.
  std::string receive(std::chrono::milliseconds timeout, bool& closed,
                      std::size_t max_bytes = 1 << 16) {
    closed = false;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(timeout.count())) <= 0) return {};
    std::string out(max_bytes, '\0');
    const auto n = ::recv(fd_, out.data(), out.size(), 0);
    if (n <= 0) {
      closed = true;
      return {};
    }
    out.resize(static_cast<std::size_t>(n));
    return out;
  }

  // Reads until the text so far contains `marker`, the peer closes, or
  // `timeout` passes in all; returns what was read.
  std::string receiveUntil(const std::string& marker, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::string text;
    while (text.find(marker) == std::string::npos) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) break;
      bool closed = false;
      text += receive(left, closed);
      if (closed) break;
    }
    return text;
  }

  // True when the peer closes (EOF or reset) within `timeout`, reading and
  // dropping whatever comes before.
  bool closedWithin(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return false;
      bool closed = false;
      receive(left, closed);
      if (closed) return true;
    }
  }

 private:
  int fd_ = -1;
};

}  // namespace ta::test
