#pragma once
// Loopback sockets for the tests' own relays (tcp_proxy.hpp, tls_front.hpp):
// a listener on a port the kernel chooses, a connection to a port, and one
// accept that gives up after a short poll so an accept loop can see its stop
// flag. Integration tests only.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <stdexcept>
#include <string>

namespace ta::test {

struct LoopbackListener {
  int fd = -1;
  unsigned short port = 0;
};

// Listens on 127.0.0.1 at a port chosen by the kernel; throws naming `who`.
inline LoopbackListener listenOnLoopback(const std::string& who) {
  LoopbackListener l;
  l.fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  if (l.fd < 0 || bind(l.fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      listen(l.fd, 64) != 0 || getsockname(l.fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    if (l.fd >= 0) close(l.fd);
    throw std::runtime_error(who + ": cannot listen on loopback");
  }
  l.port = ntohs(addr.sin_port);
  return l;
}

// A connection to 127.0.0.1:port, or -1 when nothing listens there.
inline int connectToLoopback(unsigned short port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(port);
  if (fd >= 0 && connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) return fd;
  if (fd >= 0) close(fd);
  return -1;
}

// A connection accepted within 20 ms, or -1.
inline int acceptSoon(int listen_fd) {
  pollfd p{listen_fd, POLLIN, 0};
  if (poll(&p, 1, 20) <= 0) return -1;
  return accept(listen_fd, nullptr, nullptr);
}

}  // namespace ta::test
