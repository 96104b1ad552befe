#include "push_http.hpp"

#include <curl/curl.h>

#include <atomic>
#include <cstdlib>
#include <ctime>
#include <string_view>

#include "ta/core/version.hpp"

namespace ta::tools {
namespace {

std::atomic<bool> g_abort{false};

std::size_t appendBody(char* data, std::size_t size, std::size_t n, void* user) {
  static_cast<std::string*>(user)->append(data, size * n);
  return size * n;
}

// Retry-After (RFC 9110 section 10.2.3): delay-seconds or an HTTP-date.
std::optional<double> parseRetryAfter(std::string_view value) {
  while (!value.empty() && (value.front() == ' ' || value.front() == '\t')) value.remove_prefix(1);
  while (!value.empty() && (value.back() == ' ' || value.back() == '\t' || value.back() == '\r' ||
                            value.back() == '\n'))
    value.remove_suffix(1);
  if (value.empty()) return std::nullopt;
  bool digits = true;
  for (const char c : value) digits = digits && c >= '0' && c <= '9';
  if (digits) {
    if (value.size() > 9) return std::nullopt;  // past 30 years is not a delay
    return std::strtod(std::string(value).c_str(), nullptr);
  }
  const std::time_t when = curl_getdate(std::string(value).c_str(), nullptr);
  if (when < 0) return std::nullopt;
  const double delay = std::difftime(when, std::time(nullptr));
  return delay > 0 ? delay : 0.0;
}

struct HeaderSink {
  std::optional<double> retry_after_s;
};

std::size_t readHeader(char* data, std::size_t size, std::size_t n, void* user) {
  const std::string_view line(data, size * n);
  constexpr std::string_view kName = "retry-after:";
  if (line.size() > kName.size()) {
    bool match = true;
    for (std::size_t i = 0; i < kName.size() && match; ++i) {
      const char c = line[i];
      match = (c >= 'A' && c <= 'Z' ? static_cast<char>(c + 32) : c) == kName[i];
    }
    if (match) static_cast<HeaderSink*>(user)->retry_after_s = parseRetryAfter(line.substr(12));
  }
  return size * n;
}

int onProgress(void*, curl_off_t, curl_off_t, curl_off_t, curl_off_t) {
  return g_abort.load() ? 1 : 0;
}

class CurlGlobal {
 public:
  CurlGlobal() : ok_(curl_global_init(CURL_GLOBAL_DEFAULT) == CURLE_OK) {}
  ~CurlGlobal() {
    if (ok_) curl_global_cleanup();
  }
  bool ok() const { return ok_; }

 private:
  bool ok_;
};

}  // namespace

struct PushHttp::Impl {
  PushEndpoint endpoint;
  CURL* curl = nullptr;
  curl_slist* headers = nullptr;
  std::string user_agent = "atlas-push/" + std::string(kVersion);

  ~Impl() {
    if (curl) curl_easy_cleanup(curl);
    curl_slist_free_all(headers);
  }

  // The options of every request, after a reset of the last one's.
  void prepare(const std::string& target, std::string& body, HeaderSink& sink) {
    curl_easy_reset(curl);
    const std::string url = endpoint.url + target;
    curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
    curl_easy_setopt(curl, CURLOPT_HTTPHEADER, headers);
    curl_easy_setopt(curl, CURLOPT_USERAGENT, user_agent.c_str());
    curl_easy_setopt(curl, CURLOPT_PROTOCOLS_STR, "http,https");
    curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT, endpoint.connect_timeout_s);
    curl_easy_setopt(curl, CURLOPT_LOW_SPEED_LIMIT, 1L);
    curl_easy_setopt(curl, CURLOPT_LOW_SPEED_TIME, endpoint.stall_timeout_s);
    curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, appendBody);
    curl_easy_setopt(curl, CURLOPT_WRITEDATA, &body);
    curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, readHeader);
    curl_easy_setopt(curl, CURLOPT_HEADERDATA, &sink);
    curl_easy_setopt(curl, CURLOPT_NOPROGRESS, 0L);
    curl_easy_setopt(curl, CURLOPT_XFERINFOFUNCTION, onProgress);
    if (endpoint.proxy) curl_easy_setopt(curl, CURLOPT_PROXY, endpoint.proxy->c_str());
    if (!endpoint.ca_file.empty()) curl_easy_setopt(curl, CURLOPT_CAINFO, endpoint.ca_file.c_str());
  }

  HttpAnswer perform(std::string& body, HeaderSink& sink) {
    HttpAnswer answer;
    char message[CURL_ERROR_SIZE] = {};
    curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, message);
    const CURLcode rc = g_abort ? CURLE_ABORTED_BY_CALLBACK : curl_easy_perform(curl);
    if (rc != CURLE_OK) {
      answer.network_error = message[0] ? message : curl_easy_strerror(rc);
      return answer;
    }
    answer.answered = true;
    curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &answer.status);
    answer.body = std::move(body);
    answer.retry_after_s = sink.retry_after_s;
    return answer;
  }
};

PushHttp::PushHttp(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
PushHttp::~PushHttp() = default;

Result<std::unique_ptr<PushHttp>> PushHttp::make(const PushEndpoint& endpoint) {
  static CurlGlobal global;  // once per process, before any handle
  if (!global.ok()) return Error::internal("push", "libcurl could not start");
  auto impl = std::make_unique<Impl>();
  impl->endpoint = endpoint;
  std::string& url = impl->endpoint.url;
  if (url.rfind("http://", 0) != 0 && url.rfind("https://", 0) != 0)
    return Error::invalid("--url", "must start with http:// or https://, got '" + url + "'");
  while (!url.empty() && url.back() == '/') url.pop_back();
  impl->curl = curl_easy_init();
  if (!impl->curl) return Error::internal("push", "libcurl could not make a handle");
  // Each call copies its string; the token stays in this list only.
  impl->headers = curl_slist_append(nullptr, ("Authorization: Bearer " + endpoint.token).c_str());
  impl->headers = curl_slist_append(impl->headers, "Accept: application/json");
  return std::unique_ptr<PushHttp>(new PushHttp(std::move(impl)));
}

HttpAnswer PushHttp::putScan(const ScanId& id, const std::string& meta, const std::string& points,
                             const std::string& points_type, const std::string& points_name) {
  std::string body;
  HeaderSink sink;
  impl_->prepare("/v1/scans/" + id.str(), body, sink);
  CURL* curl = impl_->curl;
  curl_mime* form = curl_mime_init(curl);
  curl_mimepart* part = curl_mime_addpart(form);
  curl_mime_name(part, "meta");
  curl_mime_filename(part, "scan.json");
  curl_mime_type(part, "application/json");
  curl_mime_data(part, meta.data(), meta.size());
  part = curl_mime_addpart(form);
  curl_mime_name(part, "points");
  curl_mime_filename(part, points_name.c_str());
  curl_mime_type(part, points_type.c_str());
  curl_mime_data(part, points.data(), points.size());
  curl_easy_setopt(curl, CURLOPT_MIMEPOST, form);
  curl_easy_setopt(curl, CURLOPT_CUSTOMREQUEST, "PUT");
  // Always, not only past libcurl's size threshold: atlasd answers a token
  // it refuses before the body (api/include/ta/api/service.hpp), so a
  // rover on a thin link does not send megabytes to hear 401.
  curl_slist* headers = curl_slist_append(nullptr, "Expect: 100-continue");
  for (curl_slist* h = impl_->headers; h; h = h->next)
    headers = curl_slist_append(headers, h->data);
  curl_easy_setopt(curl, CURLOPT_HTTPHEADER, headers);
  HttpAnswer answer = impl_->perform(body, sink);
  curl_easy_setopt(curl, CURLOPT_MIMEPOST, nullptr);
  curl_mime_free(form);
  curl_slist_free_all(headers);
  return answer;
}

HttpAnswer PushHttp::getScan(const ScanId& id, long wait_ms) {
  std::string body;
  HeaderSink sink;
  impl_->prepare("/v1/scans/" + id.str() + "?wait_ms=" + std::to_string(wait_ms), body, sink);
  // The server holds a long poll silent up to wait_ms: not a stall.
  curl_easy_setopt(impl_->curl, CURLOPT_LOW_SPEED_TIME,
                   impl_->endpoint.stall_timeout_s + (wait_ms + 999) / 1000);
  return impl_->perform(body, sink);
}

void PushHttp::abortTransfers() {
  g_abort = true;
}

bool PushHttp::aborted() {
  return g_abort;
}

}  // namespace ta::tools
