#pragma once
// An https front the test runs on a loopback port chosen by the kernel: TLS
// (OpenSSL) with a self-signed certificate for 127.0.0.1 made here, each
// connection's bytes relayed in the clear to a plain HTTP server behind it
// (atlasd speaks no TLS; a site puts such a front before it). The
// certificate's PEM is what a client is given as its CA file. Integration
// tests only.

#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/ssl.h>
#include <openssl/x509v3.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "support/loopback.hpp"

namespace ta::test {

class TlsFront {
 public:
  explicit TlsFront(unsigned short upstream_port) : upstream_(upstream_port) {
    makeCertificate();
    ctx_ = SSL_CTX_new(TLS_server_method());
    if (!ctx_ || SSL_CTX_use_certificate(ctx_, cert_) != 1 ||
        SSL_CTX_use_PrivateKey(ctx_, key_) != 1)
      throw std::runtime_error("tls front: cannot set up the TLS context");
    const LoopbackListener listener = listenOnLoopback("tls front");
    listen_fd_ = listener.fd;
    port_ = listener.port;
    acceptor_ = std::thread([this] { acceptLoop(); });
  }

  ~TlsFront() {
    stop_ = true;
    acceptor_.join();
    {
      std::lock_guard lock(mu_);
      for (auto& t : links_) t.join();
    }
    close(listen_fd_);
    SSL_CTX_free(ctx_);
    X509_free(cert_);
    EVP_PKEY_free(key_);
  }
  TlsFront(const TlsFront&) = delete;
  TlsFront& operator=(const TlsFront&) = delete;

  unsigned short port() const { return port_; }
  // The certificate, PEM: the CA file a client trusts it by.
  const std::string& certificatePem() const { return cert_pem_; }
  // Connections whose TLS handshake failed (a client that does not trust us).
  int failedHandshakes() const { return failed_handshakes_; }

 private:
  void makeCertificate() {
    key_ = EVP_EC_gen("P-256");
    cert_ = X509_new();
    if (!key_ || !cert_) throw std::runtime_error("tls front: no key");
    X509_set_version(cert_, 2);
    ASN1_INTEGER_set(X509_get_serialNumber(cert_), 1);
    X509_gmtime_adj(X509_getm_notBefore(cert_), -3600);
    X509_gmtime_adj(X509_getm_notAfter(cert_), 86400);
    X509_set_pubkey(cert_, key_);
    X509_NAME* name = X509_get_subject_name(cert_);
    X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC,
                               reinterpret_cast<const unsigned char*>("127.0.0.1"), -1, -1, 0);
    X509_set_issuer_name(cert_, name);
    X509V3_CTX v3;
    X509V3_set_ctx_nodb(&v3);
    X509V3_set_ctx(&v3, cert_, cert_, nullptr, nullptr, 0);
    for (const auto& [nid, value] : {std::pair{NID_subject_alt_name, "IP:127.0.0.1"},
                                     std::pair{NID_basic_constraints, "critical,CA:TRUE"}}) {
      X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &v3, nid, value);
      if (!ext || X509_add_ext(cert_, ext, -1) != 1)
        throw std::runtime_error("tls front: extension");
      X509_EXTENSION_free(ext);
    }
    if (X509_sign(cert_, key_, EVP_sha256()) == 0) throw std::runtime_error("tls front: sign");
    BIO* bio = BIO_new(BIO_s_mem());
    PEM_write_bio_X509(bio, cert_);
    char* data = nullptr;
    const long n = BIO_get_mem_data(bio, &data);
    cert_pem_.assign(data, static_cast<std::size_t>(n));
    BIO_free(bio);
  }

  void acceptLoop() {
    while (!stop_) {
      const int client = acceptSoon(listen_fd_);
      if (client < 0) continue;
      std::lock_guard lock(mu_);
      links_.emplace_back([this, client] { relay(client); });
    }
  }

  // The handshake, then both ways until either side closes or the front stops.
  void relay(int client) {
    timeval timeout{5, 0};  // a handshake that stalls ends the link, not the test
    setsockopt(client, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
    SSL* ssl = SSL_new(ctx_);
    SSL_set_fd(ssl, client);
    const int server = SSL_accept(ssl) == 1 ? connectToLoopback(upstream_) : -1;
    if (server < 0) ++failed_handshakes_;
    char buf[16384];
    bool open = server >= 0;
    while (open && !stop_) {
      pollfd p[2] = {{client, POLLIN, 0}, {server, POLLIN, 0}};
      if (SSL_pending(ssl) == 0 && poll(p, 2, 20) <= 0) continue;
      if (SSL_pending(ssl) > 0 || (p[0].revents & (POLLIN | POLLHUP | POLLERR))) {
        const int n = SSL_read(ssl, buf, sizeof buf);
        open = n > 0 && send(server, buf, static_cast<std::size_t>(n), MSG_NOSIGNAL) == n;
      }
      if (open && (p[1].revents & (POLLIN | POLLHUP | POLLERR))) {
        const ssize_t n = recv(server, buf, sizeof buf, 0);
        open = n > 0 && SSL_write(ssl, buf, static_cast<int>(n)) == n;
      }
    }
    SSL_shutdown(ssl);
    SSL_free(ssl);
    if (server >= 0) close(server);
    close(client);
    ERR_clear_error();
  }

  unsigned short upstream_;
  EVP_PKEY* key_ = nullptr;
  X509* cert_ = nullptr;
  std::string cert_pem_;
  SSL_CTX* ctx_ = nullptr;
  int listen_fd_ = -1;
  unsigned short port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<int> failed_handshakes_{0};
  std::mutex mu_;
  std::vector<std::thread> links_;
  std::thread acceptor_;  // last: started once the rest is set up
};

}  // namespace ta::test
