#include "support/pg_cluster.hpp"

#include <fcntl.h>
#include <grp.h>
#include <libpq-fe.h>
#include <pwd.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

namespace ta::test {
namespace {

namespace fs = std::filesystem;

const std::string kBin = "/usr/lib/postgresql/15/bin/";
constexpr const char* kPort = "5432";  // names the socket file only: no TCP
// Bumped when the template's making changes (initdb options, databases).
constexpr const char* kTemplateFormat = "1";

// Who the server runs as: `postgres` under root, else ourselves.
struct RunAs {
  bool switch_user = false;
  uid_t uid = 0;
  gid_t gid = 0;
};

RunAs serverUser() {
  RunAs as;
  if (geteuid() != 0) return as;
  const passwd* pw = getpwnam("postgres");
  if (!pw) {
    throw std::runtime_error(
        "pg cluster: the tests run as root and there is no `postgres` user to run the server as "
        "(install postgresql-15: make deps)");
  }
  as.switch_user = true;
  as.uid = pw->pw_uid;
  as.gid = pw->pw_gid;
  return as;
}

std::string tail(const fs::path& log, std::size_t max_chars = 1500) {
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  if (text.size() > max_chars) text = "..." + text.substr(text.size() - max_chars);
  return text.empty() ? "(empty log)" : text;
}

// Forks `program args...` as the server's user with stdout and stderr
// appended to `log`; `die_with_us` asks the kernel to SIGQUIT it (an
// immediate shutdown, for the postmaster) when this thread exits. Returns
// the child's pid.
pid_t spawn(const RunAs& as, const std::string& program, const std::vector<std::string>& args,
            const fs::path& log, bool die_with_us) {
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("pg cluster: fork failed: " + std::string(strerror(errno)));
  if (pid > 0) return pid;
  const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  if (fd < 0) _exit(126);
  if (as.switch_user && fchown(fd, as.uid, as.gid) != 0) _exit(126);
  dup2(fd, STDOUT_FILENO);
  dup2(fd, STDERR_FILENO);
  close(fd);
  if (as.switch_user) {
    if (setgroups(0, nullptr) != 0 || setgid(as.gid) != 0 || setuid(as.uid) != 0) _exit(125);
  }
  // After the user switch: changing credentials clears the death signal.
  if (die_with_us) {
    if (prctl(PR_SET_PDEATHSIG, SIGQUIT) != 0) _exit(125);
    if (getppid() != parent) _exit(125);  // the parent is already gone
  }
  std::vector<std::string> all = {program};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  execv(program.c_str(), argv.data());
  _exit(127);
}

// Runs a program to its end as the server's user; throws naming `step` and
// the log's tail when it does not exit 0.
void run(const RunAs& as, const std::string& step, const std::string& program,
         const std::vector<std::string>& args, const fs::path& log) {
  const pid_t pid = spawn(as, program, args, log, false);
  int status = 0;
  if (waitpid(pid, &status, 0) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    throw std::runtime_error("pg cluster: " + step + " failed (" + program + " exit " +
                             std::to_string(code) +
                             (code == 127   ? ", not installed? make deps"
                              : code == 125 ? ", cannot switch to its user"
                                            : "") +
                             "):\n" + tail(log));
  }
}

void chownTo(const RunAs& as, const fs::path& p) {
  if (as.switch_user && chown(p.c_str(), as.uid, as.gid) != 0) {
    throw std::runtime_error("pg cluster: cannot give " + p.string() +
                             " to the postgres user: " + strerror(errno));
  }
}

// The first line of a program's output, or "" when it cannot run.
std::string firstLine(const std::string& command) {
  std::unique_ptr<FILE, int (*)(FILE*)> p(popen(command.c_str(), "r"), pclose);
  if (!p) return "";
  char buf[256] = {};
  if (!std::fgets(buf, sizeof buf, p.get())) return "";
  std::string s(buf);
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  return s;
}

// The template's name: the server's and PostGIS's versions, so that an
// upgraded package never starts from a data folder of the old one.
std::string templateKey() {
  std::string key = firstLine(kBin + "postgres -V") + " postgis " +
                    firstLine(
                        "grep -h default_version "
                        "/usr/share/postgresql/15/extension/postgis.control") +
                    " format " + kTemplateFormat;
  for (char& c : key) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '-') c = '_';
  }
  return key;
}

fs::path templateRoot() {
#ifdef TA_PG_TEMPLATE_ROOT
  return fs::path(TA_PG_TEMPLATE_ROOT);
#else
  return fs::temp_directory_path() / "ta-pg-templates";
#endif
}

// Whether `pid` runs: a zombie (killed, not yet reaped by a parent that was
// killed with it) does not.
bool running(pid_t pid) {
  if (kill(pid, 0) != 0 && errno == ESRCH) return false;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  std::getline(stat, line);
  const std::size_t close = line.rfind(')');
  return close == std::string::npos || close + 2 >= line.size() || line[close + 2] != 'Z';
}

// Folders of clusters whose test process died (a crash, a ctest timeout):
// their server died with it (parent-death signal), their files did not.
void removeOrphans() {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(fs::temp_directory_path(), ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("ta-pg-", 0) != 0 || name == "ta-pg-templates") continue;
    std::ifstream owner(entry.path() / "owner_pid");
    long pid = 0;
    if (!(owner >> pid) || pid <= 0) continue;
    if (running(static_cast<pid_t>(pid))) continue;
    fs::remove_all(entry.path(), ec);
  }
}

std::string sqlOk(PGconn* c, const std::string& sql) {
  std::unique_ptr<PGresult, void (*)(PGresult*)> r(PQexec(c, sql.c_str()), PQclear);
  const auto status = PQresultStatus(r.get());
  if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) {
    return "'" + sql + "': " + PQerrorMessage(c);
  }
  return "";
}

// Runs statements on `url` in order; throws naming the one that fails.
void execAll(const std::string& url, const std::vector<std::string>& statements) {
  std::unique_ptr<PGconn, void (*)(PGconn*)> c(PQconnectdb(url.c_str()), PQfinish);
  if (PQstatus(c.get()) != CONNECTION_OK) {
    throw std::runtime_error("pg cluster: cannot connect to " + url + ": " +
                             PQerrorMessage(c.get()));
  }
  for (const auto& sql : statements) {
    if (const std::string e = sqlOk(c.get(), sql); !e.empty()) {
      throw std::runtime_error("pg cluster: " + e);
    }
  }
}

}  // namespace

PgCluster::PgCluster(const PgServerSettings& settings) : settings_(settings) {
  const RunAs as = serverUser();
  removeOrphans();
  std::random_device rd;
  for (int attempt = 0;; ++attempt) {
    folder_ = fs::temp_directory_path() / ("ta-pg-" + std::to_string(rd() % 1000000000u));
    if (fs::create_directory(folder_)) break;
    if (attempt == 100) throw std::runtime_error("pg cluster: cannot create a temporary folder");
  }
  std::ofstream(folder_ / "owner_pid") << getpid() << "\n";
  chownTo(as, folder_);
  url_ = urlOf("atlas");
  const fs::path data = folder_ / "data";
  const fs::path log = folder_ / "server.log";
  const fs::path tmpl = templateRoot() / templateKey();
  try {
    if (fs::exists(tmpl / "data" / "PG_VERSION")) {
      run(as, "copying the template cluster " + tmpl.string(), "/bin/cp",
          {"-a", (tmpl / "data").string(), data.string()}, log);
      startServer();
      return;
    }
    run(as, "initdb", kBin + "initdb",
        {"-D", data.string(), "-U", "postgres", "-A", "trust", "-E", "UTF8", "--no-locale",
         "--no-sync", "--wal-segsize=1"},
        log);
    startServer();
    // PostGIS in a template database of its own: CREATE DATABASE ... TEMPLATE
    // copies it in a fraction of what CREATE EXTENSION costs.
    execAll(urlOf("postgres"), {"CREATE DATABASE ta_postgis", "CREATE DATABASE atlas"});
    execAll(urlOf("ta_postgis"), {"CREATE EXTENSION postgis"});
    execAll(urlOf("atlas"), {"CREATE EXTENSION postgis"});
    execAll(urlOf("postgres"), {"ALTER DATABASE ta_postgis IS_TEMPLATE true"});
    // Kept for the next cluster: a clean stop, a copy, then one rename, so a
    // template is whole or absent (two makers race harmlessly).
    std::error_code ec;
    fs::create_directories(templateRoot(), ec);
    const fs::path staging = templateRoot() / ("staging-" + std::to_string(getpid()));
    fs::remove_all(staging, ec);
    if (!ec && fs::create_directory(staging, ec)) {
      chownTo(as, staging);
      run(as, "stopping the new cluster", kBin + "pg_ctl",
          {"stop", "-D", data.string(), "-m", "fast", "-s", "-w"}, log);
      int status = 0;
      waitpid(server_pid_, &status, 0);
      server_pid_ = -1;
      run(as, "copying the cluster to the template " + tmpl.string(), "/bin/cp",
          {"-a", data.string(), (staging / "data").string()}, log);
      fs::rename(staging, tmpl, ec);  // a racing maker's template stays
      fs::remove_all(staging, ec);
      startServer();
    }
  } catch (...) {
    shutdown();
    throw;
  }
}

void PgCluster::startServer() {
  const RunAs as = serverUser();
  const fs::path data = folder_ / "data";
  const fs::path log = folder_ / "server.log";
  // The postmaster as our own child (not daemonised by pg_ctl start), so the
  // kernel stops it when the test process dies.
  const char* durable = settings_.durable ? "on" : "off";
  server_pid_ = spawn(
      as, kBin + "postgres",
      {"-D", data.string(), "-k", folder_.string(), "-p", kPort, "-c", "listen_addresses=", "-c",
       std::string("fsync=") + durable, "-c", std::string("synchronous_commit=") + durable, "-c",
       std::string("full_page_writes=") + durable, "-c",
       "shared_buffers=" + settings_.shared_buffers},
      log, true);
  const std::string probe = urlOf("postgres");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (PQping(probe.c_str()) != PQPING_OK) {
    int status = 0;
    if (waitpid(server_pid_, &status, WNOHANG) == server_pid_) {
      server_pid_ = -1;
      throw std::runtime_error("pg cluster: the server exited at start:\n" + tail(log));
    }
    if (std::chrono::steady_clock::now() > deadline) {
      throw std::runtime_error("pg cluster: the server did not accept connections in 60 s:\n" +
                               tail(log));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

PgCluster::~PgCluster() {
  shutdown();
}

void PgCluster::shutdown() {
  if (server_pid_ > 0) {
    // SIGQUIT is what `pg_ctl stop -m immediate` sends; sent here, with no
    // fork: the shared cluster stops at exit, when a fork would run the
    // atfork handlers of libraries already torn down (PROJ's crashed so under
    // ASan). The postmaster exits once its backends have; SIGKILL after 10 s.
    kill(server_pid_, SIGQUIT);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    int status = 0;
    while (waitpid(server_pid_, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) {
        kill(server_pid_, SIGKILL);
        waitpid(server_pid_, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    server_pid_ = -1;
  }
  // The data first and owner_pid last: a kill half way leaves a folder the
  // next cluster recognises as an orphan.
  std::error_code ec;
  if (!folder_.empty()) {
    fs::remove_all(folder_ / "data", ec);
    fs::remove_all(folder_, ec);
  }
  folder_.clear();
}

std::string PgCluster::urlOf(const std::string& database) const {
  return "postgresql://postgres@/" + database + "?host=" + folder_.string() + "&port=" + kPort;
}

std::string PgCluster::createDatabase(const std::string& name) {
  if (name.empty() ||
      name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_") != std::string::npos) {
    throw std::runtime_error("pg cluster: database name '" + name +
                             "' is not lower-case letters, digits and '_'");
  }
  execAll(urlOf("postgres"), {"CREATE DATABASE " + name + " TEMPLATE ta_postgis"});
  return urlOf(name);
}

PgCluster& sharedPgCluster() {
  static std::unique_ptr<PgCluster> cluster;
  if (!cluster) cluster = std::make_unique<PgCluster>();
  return *cluster;
}

}  // namespace ta::test
