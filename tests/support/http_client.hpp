#pragma once
// A small synchronous HTTP/1.1 client for integration tests. Beast stays in
// http_client.cpp, compiled once for every test that talks to atlasd.

#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace ta::test {

struct HttpReply {
  int status = 0;
  std::string content_type;
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  bool keep_alive = false;

  // The first header of that name (case-insensitive), or empty.
  std::string header(const std::string& name) const;
};

class HttpClient {
 public:
  // Connects to 127.0.0.1:port; throws if nothing listens there.
  explicit HttpClient(unsigned short port);
  // Sends "Authorization: Bearer <bearer>" with every request.
  HttpClient(unsigned short port, const std::string& bearer);
  ~HttpClient();
  HttpClient(const HttpClient&) = delete;
  HttpClient& operator=(const HttpClient&) = delete;

  // A header sent with every request (unless the request sets it itself),
  // e.g. "Authorization".
  void setDefaultHeader(const std::string& name, const std::string& value);

  // One request on this connection and its reply (throws on I/O errors).
  // Before the first request, a connection the server closed meanwhile (its
  // pending-header timeout) is opened again.
  HttpReply request(const std::string& method, const std::string& target,
                    const std::string& body = {},
                    const std::vector<std::pair<std::string, std::string>>& headers = {});

  // Sends raw bytes (for malformed or partial requests).
  void sendRaw(const std::string& bytes);

  // Reads one reply.
  HttpReply read();

  // True when the server has closed the connection (a read returns EOF).
  bool closedByPeer();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ta::test
