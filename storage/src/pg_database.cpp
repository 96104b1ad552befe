#include "pg_database.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

namespace ta::storage::pg {
namespace {

// Type OIDs of pg_type (catalog/pg_type.dat): fixed since PostgreSQL 7.
constexpr Oid kBool = 16, kInt8 = 20, kInt2 = 21, kInt4 = 23, kOid = 26, kJsonb = 3802,
              kFloat4 = 700, kFloat8 = 701, kNumeric = 1700, kText = 25;

using ResultPtr = std::unique_ptr<PGresult, void (*)(PGresult*)>;

std::uint64_t readBigEndian(const char* p, int n) {
  std::uint64_t v = 0;
  for (int k = 0; k < n; ++k) v = (v << 8) | static_cast<unsigned char>(p[k]);
  return v;
}

std::int64_t readInt(const char* p, int n) {
  const std::uint64_t u = readBigEndian(p, n);
  const int shift = 64 - 8 * n;  // sign-extend the n-byte two's complement
  return static_cast<std::int64_t>(u << shift) >> shift;
}

double readFloat(const char* p, int n) {
  if (n == 4) {
    const auto u = static_cast<std::uint32_t>(readBigEndian(p, 4));
    float f;
    std::memcpy(&f, &u, sizeof f);
    return f;
  }
  const std::uint64_t u = readBigEndian(p, 8);
  double d;
  std::memcpy(&d, &u, sizeof d);
  return d;
}

// A binary numeric (src/backend/utils/adt/numeric.c, numeric_send) as
// decimal text: ndigits, weight, sign and dscale (int16 each), then ndigits
// base-10000 digits, the first worth 10000^weight.
std::string numericText(std::string_view b) {
  if (b.size() < 8) return "NaN";
  const auto ndigits = static_cast<int>(readInt(b.data(), 2));
  const auto weight = static_cast<int>(readInt(b.data() + 2, 2));
  const auto sign = static_cast<std::uint16_t>(readBigEndian(b.data() + 4, 2));
  const auto dscale = static_cast<int>(readInt(b.data() + 6, 2));
  if (sign == 0xC000) return "NaN";
  if (sign == 0xD000) return "Infinity";
  if (sign == 0xF000) return "-Infinity";
  if (ndigits < 0 || b.size() < 8 + 2 * static_cast<std::size_t>(ndigits)) return "NaN";
  const auto digit = [&](int k) {
    return k >= 0 && k < ndigits ? static_cast<int>(readInt(b.data() + 8 + 2 * k, 2)) : 0;
  };
  std::string out = sign == 0x4000 ? "-" : "";
  if (weight < 0) {
    out += "0";
  } else {
    for (int k = 0; k <= weight; ++k) {
      std::string group = std::to_string(digit(k));
      if (k > 0) group.insert(0, 4 - group.size(), '0');
      out += group;
    }
  }
  if (dscale > 0) {
    std::string fraction;
    for (int k = weight + 1; static_cast<int>(fraction.size()) < dscale; ++k) {
      std::string group = std::to_string(digit(k));
      group.insert(0, 4 - group.size(), '0');
      fraction += group;
    }
    out += "." + fraction.substr(0, static_cast<std::size_t>(dscale));
  }
  return out;
}

bool isIntegerType(Oid t) {
  return t == kInt8 || t == kInt4 || t == kInt2 || t == kOid || t == kBool;
}

bool isConnectionLost(PGconn* conn) {
  return conn && PQstatus(conn) != CONNECTION_OK;
}

// libpq's notices (NOTICE: relation exists, skipping) are not ours to print.
void ignoreNotice(void*, const char*) {}

}  // namespace

std::string rewritePlaceholders(std::string_view sql, int* params) {
  return rewritePlaceholders(sql, params, nullptr);
}

std::string rewritePlaceholders(std::string_view sql, int* params, std::vector<bool>* used) {
  std::string out;
  const auto use = [&](int n) {
    if (!used || n < 1) return;
    if (used->size() < static_cast<std::size_t>(n)) used->resize(static_cast<std::size_t>(n));
    (*used)[static_cast<std::size_t>(n - 1)] = true;
  };
  out.reserve(sql.size() + 16);
  int largest = 0;
  const auto digitsAt = [&](std::size_t k) {
    std::size_t e = k;
    while (e < sql.size() && sql[e] >= '0' && sql[e] <= '9') ++e;
    return e;
  };
  for (std::size_t i = 0; i < sql.size();) {
    const char c = sql[i];
    const char next = i + 1 < sql.size() ? sql[i + 1] : '\0';
    if (c == '\'' || c == '"') {  // a string or quoted name; doubled quotes stay inside
      std::size_t e = i + 1;
      while (e < sql.size()) {
        if (sql[e] == c && !(e + 1 < sql.size() && sql[e + 1] == c)) break;
        e += sql[e] == c ? 2 : 1;
      }
      e = std::min(e + 1, sql.size());
      out.append(sql.substr(i, e - i));
      i = e;
    } else if (c == '-' && next == '-') {
      const std::size_t e = std::min(sql.find('\n', i), sql.size());
      out.append(sql.substr(i, e - i));
      i = e;
    } else if (c == '/' && next == '*') {
      const std::size_t end = sql.find("*/", i + 2);
      const std::size_t e = end == std::string_view::npos ? sql.size() : end + 2;
      out.append(sql.substr(i, e - i));
      i = e;
    } else if (c == '$' && next >= '0' && next <= '9') {  // already PostgreSQL's form
      const std::size_t e = digitsAt(i + 1);
      const int n = std::atoi(std::string(sql.substr(i + 1, e - i - 1)).c_str());
      largest = std::max(largest, n);
      use(n);
      out.append(sql.substr(i, e - i));
      i = e;
    } else if (c == '$') {  // $tag$ ... $tag$, a dollar-quoted body
      std::size_t e = i + 1;
      while (e < sql.size() && (std::isalnum(static_cast<unsigned char>(sql[e])) || sql[e] == '_'))
        ++e;
      if (e < sql.size() && sql[e] == '$') {
        const std::string_view tag = sql.substr(i, e - i + 1);
        const std::size_t close = sql.find(tag, e + 1);
        const std::size_t stop = close == std::string_view::npos ? sql.size() : close + tag.size();
        out.append(sql.substr(i, stop - i));
        i = stop;
      } else {
        out += c;
        ++i;
      }
    } else if (c == '?') {
      const std::size_t e = digitsAt(i + 1);
      int n = largest + 1;
      if (e > i + 1) n = std::atoi(std::string(sql.substr(i + 1, e - i - 1)).c_str());
      largest = std::max(largest, n);
      use(n);
      out += "$" + std::to_string(n);
      i = e;
    } else {
      out += c;
      ++i;
    }
  }
  if (params) *params = largest;
  return out;
}

std::string redactedUrl(std::string_view url) {
  const std::size_t scheme = url.find("://");
  if (scheme == std::string_view::npos) return std::string(url);
  const std::size_t start = scheme + 3;
  const std::size_t at = url.find('@', start);
  const std::size_t slash = url.find('/', start);
  if (at == std::string_view::npos || (slash != std::string_view::npos && slash < at))
    return std::string(url);
  const std::size_t colon = url.find(':', start);
  if (colon == std::string_view::npos || colon > at) return std::string(url);
  return std::string(url.substr(0, colon + 1)) + "***" + std::string(url.substr(at));
}

Error pgError(PGconn* conn, const PGresult* result, std::string_view where) {
  const std::string w(where);
  const char* state = result ? PQresultErrorField(result, PG_DIAG_SQLSTATE) : nullptr;
  std::string detail;
  if (result) {
    const char* primary = PQresultErrorField(result, PG_DIAG_MESSAGE_PRIMARY);
    const char* extra = PQresultErrorField(result, PG_DIAG_MESSAGE_DETAIL);
    detail = primary ? primary : PQresultErrorMessage(result);
    if (extra) detail += std::string(" (") + extra + ")";
  }
  if (detail.empty() && conn) detail = PQerrorMessage(conn);
  while (!detail.empty() && (detail.back() == '\n' || detail.back() == ' ')) detail.pop_back();
  if (!state) {
    // No SQLSTATE: the connection itself failed (refused, lost, reset).
    if (detail.empty()) detail = "the connection to the server failed";
    if (detail.find("too many clients") != std::string::npos ||
        detail.find("too many connections") != std::string::npos ||
        detail.find("connection slots are reserved") != std::string::npos) {
      return Error::busy(w, detail);
    }
    return Error::io(w, detail);
  }
  const std::string s(state);
  detail += " [SQLSTATE " + s + "]";
  const std::string cls = s.substr(0, 2);
  // Retry later: another writer won, or the server is full.
  if (s == "40001" || s == "40P01" || s == "55P03" || s == "53300" || s == "57014")
    return Error::busy(w, detail);
  if (cls == "23") return Error::conflict(w, detail);  // integrity constraint violation
  if (cls == "08" || s == "53100" || s == "53200" || s == "58030" || s == "25006" || s == "42501" ||
      s == "57P01" || s == "57P02" || s == "57P03") {
    return Error::io(w, detail);  // connection, disk full, out of memory, I/O, read-only
  }
  if (s == "XX001" || s == "XX002") return Error::corrupt(w, detail);
  if (cls == "54") return Error::tooLarge(w, detail);  // program limit exceeded
  if (isConnectionLost(conn)) return Error::io(w, detail);
  return Error::internal(w, detail);
}

// ---- Statement -----------------------------------------------------------------

Statement::Param* Statement::param(int i) {
  if (i < 1 || i > params_) {
    if (!bind_error_) {
      bind_error_ = Error::internal(
          "postgresql", "bind index " + std::to_string(i) + " of a statement with " +
                            std::to_string(params_) + " parameters: " + sql_.substr(0, 200));
    }
    return nullptr;
  }
  return &values_[static_cast<std::size_t>(i - 1)];
}

Statement& Statement::bind(int i, std::int64_t v) {
  if (Param* p = param(i)) *p = {false, false, std::to_string(v)};
  return *this;
}

Statement& Statement::bind(int i, double v) {
  Param* p = param(i);
  if (!p) return *this;
  std::string text;
  if (std::isnan(v)) {
    text = "NaN";
  } else if (std::isinf(v)) {
    text = v > 0 ? "Infinity" : "-Infinity";
  } else {
    char buf[32];
    // The shortest text that reads back as the same double.
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    text.assign(buf, r.ptr);
  }
  *p = {false, false, std::move(text)};
  return *this;
}

Statement& Statement::bind(int i, std::string_view text) {
  if (Param* p = param(i)) *p = {false, false, std::string(text)};
  return *this;
}

Statement& Statement::bindBlob(int i, std::string_view bytes) {
  if (Param* p = param(i)) *p = {false, true, std::string(bytes)};
  return *this;
}

Statement& Statement::bindNull(int i) {
  if (Param* p = param(i)) *p = Param{};
  return *this;
}

Status Statement::execute() {
  if (bind_error_) return *bind_error_;
  std::vector<const char*> values(values_.size());
  std::vector<int> lengths(values_.size()), formats(values_.size());
  for (std::size_t k = 0; k < values_.size(); ++k) {
    const Param& p = values_[k];
    values[k] = p.null ? nullptr : p.bytes.data();
    lengths[k] = static_cast<int>(p.bytes.size());
    formats[k] = p.binary ? 1 : 0;
  }
  result_.reset(PQexecPrepared(conn_, name_.c_str(), params_, values.data(), lengths.data(),
                               formats.data(), /*resultFormat binary*/ 1));
  const auto status = PQresultStatus(result_.get());
  if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) {
    Error e = pgError(conn_, result_.get(), "postgresql");
    result_.reset();
    return e;
  }
  row_ = -1;
  return {};
}

Result<bool> Statement::step() {
  if (!result_) TA_RETURN_IF_ERROR(execute());
  if (row_ + 1 >= PQntuples(result_.get())) {
    row_ = PQntuples(result_.get());
    return false;
  }
  ++row_;
  return true;
}

Status Statement::run() {
  if (!result_) return execute();
  return {};
}

void Statement::reset() {
  result_.reset();
  row_ = -1;
  for (Param& p : values_) p = Param{};
  bind_error_.reset();
}

std::int64_t Statement::changes() const {
  if (!result_) return 0;
  return std::strtoll(PQcmdTuples(result_.get()), nullptr, 10);
}

bool Statement::columnIsNull(int i) const {
  return !result_ || row_ < 0 || row_ >= PQntuples(result_.get()) || i < 0 ||
         i >= PQnfields(result_.get()) || PQgetisnull(result_.get(), row_, i);
}

std::string_view Statement::raw(int i) const {
  if (columnIsNull(i)) return {};
  return {PQgetvalue(result_.get(), row_, i),
          static_cast<std::size_t>(PQgetlength(result_.get(), row_, i))};
}

std::int64_t Statement::columnInt(int i) const {
  const std::string_view b = raw(i);
  if (b.empty()) return 0;  // NULL reads as 0, as in SQLite
  const Oid t = PQftype(result_.get(), i);
  if (isIntegerType(t)) return readInt(b.data(), static_cast<int>(b.size()));
  if (t == kFloat8 || t == kFloat4) {
    const double d = readFloat(b.data(), static_cast<int>(b.size()));
    if (!(std::abs(d) < 9.2e18)) return 0;
    return static_cast<std::int64_t>(d);
  }
  const std::string text = t == kNumeric ? numericText(b) : std::string(b);
  return std::strtoll(text.c_str(), nullptr, 10);
}

double Statement::columnDouble(int i) const {
  const std::string_view b = raw(i);
  if (b.empty()) return 0;
  const Oid t = PQftype(result_.get(), i);
  if (t == kFloat8 || t == kFloat4) return readFloat(b.data(), static_cast<int>(b.size()));
  if (isIntegerType(t)) return static_cast<double>(readInt(b.data(), static_cast<int>(b.size())));
  const std::string text = t == kNumeric ? numericText(b) : std::string(b);
  return std::strtod(text.c_str(), nullptr);
}

std::string Statement::columnText(int i) const {
  const std::string_view b = raw(i);
  if (b.empty()) return {};
  const Oid t = PQftype(result_.get(), i);
  if (isIntegerType(t)) return std::to_string(readInt(b.data(), static_cast<int>(b.size())));
  if (t == kFloat8 || t == kFloat4) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, columnDouble(i));
    return std::string(buf, r.ptr);
  }
  if (t == kNumeric) return numericText(b);
  if (t == kJsonb && !b.empty()) return std::string(b.substr(1));  // a version byte, then text
  return std::string(b);
}

std::string_view Statement::columnBlob(int i) const {
  return raw(i);
}

// ---- Database ------------------------------------------------------------------

Result<std::unique_ptr<Database>> Database::open(const std::string& url, Mode mode,
                                                 bool fsync_each_commit) {
  const std::string shown = redactedUrl(url);
  if (url.rfind("postgresql://", 0) != 0 && url.rfind("postgres://", 0) != 0) {
    return Error::invalid("atlas", "'" + shown + "' is not a postgresql:// URL");
  }
  char* parse_error = nullptr;
  PQconninfoOption* parsed = PQconninfoParse(url.c_str(), &parse_error);
  if (!parsed) {
    std::string why = parse_error ? parse_error : "libpq cannot read it";
    PQfreemem(parse_error);
    while (!why.empty() && why.back() == '\n') why.pop_back();
    return Error::invalid("atlas", "'" + shown + "' is not a PostgreSQL URL: " + why);
  }
  PQconninfoFree(parsed);
  // Our defaults first; what the URL says overrides them (expand_dbname).
  const char* keys[] = {"connect_timeout", "fallback_application_name", "dbname", nullptr};
  const char* values[] = {"10", "terrain-atlas", url.c_str(), nullptr};
  PGconn* conn = PQconnectdbParams(keys, values, /*expand_dbname*/ 1);
  if (!conn) return Error::io("atlas", "cannot connect to '" + shown + "': out of memory");
  std::unique_ptr<Database> db(new Database(conn, shown));
  if (PQstatus(conn) != CONNECTION_OK) {
    Error e = pgError(conn, nullptr, "atlas");
    e.detail = "cannot connect to '" + shown + "': " + e.detail;
    return e;
  }
  PQsetNoticeProcessor(conn, ignoreNotice, nullptr);
  std::string settings = "SET TIME ZONE 'UTC'";
  if (mode == Mode::kReadOnly) settings += "; SET default_transaction_read_only = on";
  if (!fsync_each_commit) settings += "; SET synchronous_commit = off";
  TA_RETURN_IF_ERROR(db->exec(settings, "atlas"));
  return db;
}

Database::~Database() {
  cache_.clear();
  PQfinish(conn_);
}

Status Database::exec(const std::string& sql, std::string_view where) {
  // PQexec runs several statements in one call; its result is the last one's,
  // and it stops at the first that fails.
  ResultPtr r(PQexec(conn_, sql.c_str()), PQclear);
  const auto status = PQresultStatus(r.get());
  if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK && status != PGRES_EMPTY_QUERY) {
    return pgError(conn_, r.get(), where);
  }
  return {};
}

Result<Query> Database::prepare(const std::string& sql) {
  if (const auto it = cache_.find(sql); it != cache_.end()) {
    it->second->reset();
    return Query(it->second.get());
  }
  int params = 0;
  std::vector<bool> used;
  const std::string rewritten = rewritePlaceholders(sql, &params, &used);
  used.resize(static_cast<std::size_t>(params));
  const std::string name = "ta_" + std::to_string(cache_.size() + 1);
  // The server infers each parameter's type from where it stands (type 0);
  // one the SQL never names (SQLite numbers them freely, and a statement
  // built in parts may skip some) is text, which it would refuse to guess.
  std::vector<Oid> types(used.size(), 0);
  for (std::size_t k = 0; k < used.size(); ++k) {
    if (!used[k]) types[k] = kText;
  }
  ResultPtr r(PQprepare(conn_, name.c_str(), rewritten.c_str(), params,
                        types.empty() ? nullptr : types.data()),
              PQclear);
  if (PQresultStatus(r.get()) != PGRES_COMMAND_OK) {
    Error e = pgError(conn_, r.get(), "postgresql");
    e.detail += ": " + sql.substr(0, 200);
    return e;
  }
  auto [it, inserted] =
      cache_.emplace(sql, std::make_unique<Statement>(conn_, name, rewritten, params));
  return Query(it->second.get());
}

// ---- Transactions ----------------------------------------------------------------

Status Database::beginTransaction(TransactionKind kind) {
  switch (kind) {
    case TransactionKind::kImmediate:
      return exec("BEGIN ISOLATION LEVEL SERIALIZABLE");
    case TransactionKind::kRowLocks:
      return exec("BEGIN ISOLATION LEVEL READ COMMITTED");
    case TransactionKind::kDeferred:
      break;
  }
  return exec("BEGIN ISOLATION LEVEL REPEATABLE READ");
}

void Database::rollbackTransaction() {
  static_cast<void>(exec("ROLLBACK"));
}

Status Database::commitTransaction() {
  if (PQtransactionStatus(conn_) == PQTRANS_INERROR) {
    rollbackTransaction();
    return Error::internal("transaction",
                           "a statement of the transaction failed; it was rolled back");
  }
  ResultPtr r(PQexec(conn_, "COMMIT"), PQclear);
  if (PQresultStatus(r.get()) != PGRES_COMMAND_OK) {
    Error e = pgError(conn_, r.get(), "postgresql");
    rollbackTransaction();
    return e;
  }
  if (std::string_view(PQcmdStatus(r.get())) == "ROLLBACK") {
    return Error::internal("transaction", "the server rolled the transaction back");
  }
  return {};
}

}  // namespace ta::storage::pg
