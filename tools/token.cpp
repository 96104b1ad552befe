// `atlas token create|list|revoke --db ATLAS`: the bearer tokens atlasd
// accepts (api/include/ta/api/service.hpp says who may call what). The
// atlas keeps only each token's SHA-256, so `create` is the one moment the
// token exists in the clear: it goes to stdout alone, one line, for a script
// to capture; everything said about it goes to stderr.

#include <cstdio>
#include <memory>
#include <string>

#include "command.hpp"
#include "ta/core/time.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/tokens.hpp"

namespace ta::tools {
namespace {

struct TokenCreateOptions {
  std::string db;
  std::string role;
  std::string name;
};

struct TokenListOptions {
  std::string db;
};

struct TokenRevokeOptions {
  std::string db;
  std::string name;
};

Status checkName(const std::string& name) {
  if (storage::validTokenName(name)) return {};
  return Error::invalid(
      "--name",
      "must be ID or ID@LABEL, at most 64 characters of A-Z a-z 0-9 . _ - (a rover "
      "token's ID is its rover id), got '" +
          name + "'");
}

Status checkCreate(const TokenCreateOptions& o) {
  TA_RETURN_IF_ERROR(checkName(o.name));
  if (auto role = storage::parseRole(o.role, "--role"); !role.ok()) return role.error();
  return {};
}

int runTokenCreate(const TokenCreateOptions& o) {
  const auto role = storage::parseRole(o.role, "--role");
  if (!role.ok()) return reportError(role.error());
  auto token = storage::generateToken();
  if (!token.ok()) return reportError(token.error());
  auto atlas = storage::Atlas::open(o.db);
  if (!atlas.ok()) return reportError(atlas.error());
  auto stored = (*atlas)->addToken(o.name, *role, storage::tokenDigest(*token));
  if (!stored.ok()) return reportError(stored.error());
  std::printf("%s\n", token->c_str());
  std::fflush(stdout);
  std::fprintf(
      stderr,
      "atlas: created %s token '%s' in %s; it is shown only this once (the atlas keeps its hash): "
      "send it as \"Authorization: Bearer <token>\"\n",
      storage::roleName(*role), o.name.c_str(), o.db.c_str());
  return 0;
}

int runTokenList(const TokenListOptions& o) {
  auto atlas = storage::Atlas::open(o.db, {.create = false, .read_only = true});
  if (!atlas.ok()) return reportError(atlas.error());
  auto tokens = (*atlas)->listTokens();
  if (!tokens.ok()) return reportError(tokens.error());
  // Never the digest: it is not the token, but nothing needs to see it.
  std::printf("%-24s %-8s %-24s %s\n", "name", "role", "created", "revoked");
  for (const auto& t : *tokens) {
    const std::string revoked = t.revoked_at_ms ? formatRfc3339(*t.revoked_at_ms) : "-";
    std::printf("%-24s %-8s %-24s %s\n", t.name.c_str(), storage::roleName(t.role),
                formatRfc3339(t.created_at_ms).c_str(), revoked.c_str());
  }
  return 0;
}

int runTokenRevoke(const TokenRevokeOptions& o) {
  auto atlas = storage::Atlas::open(o.db, {.create = false});
  if (!atlas.ok()) return reportError(atlas.error());
  if (auto st = (*atlas)->revokeToken(o.name); !st.ok()) return reportError(st.error());
  std::printf("revoked token '%s' in %s\n", o.name.c_str(), o.db.c_str());
  return 0;
}

}  // namespace

void addTokenCommand(CLI::App& root, CommandRunner& runner) {
  CLI::App* token =
      root.add_subcommand("token", "The bearer tokens atlasd accepts (stored hashed)");
  token->require_subcommand(1);

  auto c = std::make_shared<TokenCreateOptions>();
  CLI::App* create =
      token->add_subcommand("create",
                            "Make a token and print it once on stdout (the atlas keeps only its "
                            "SHA-256). Roles: rover (push scans, "
                            "only for the rover id that is the token's name up to any @label), "
                            "operator (read), admin (read, DEM, pose edits, deletes, "
                            "compaction, and push for any rover)");
  create->add_option("--db", c->db, "The atlas file (created if missing)")
      ->type_name("ATLAS")
      ->required();
  create->add_option("--role", c->role, "rover, operator or admin")->type_name("ROLE")->required();
  create
      ->add_option("--name", c->name,
                   "Who holds it, unique: ID or ID@LABEL; a rover token pushes for the rover id ID "
                   "(a label tells a rover's "
                   "tokens apart: a name stays taken after a revocation)")
      ->type_name("NAME")
      ->required();
  create->callback(
      [c, &runner] { runner = runnerFor(checkCreate(*c), [c] { return runTokenCreate(*c); }); });

  auto l = std::make_shared<TokenListOptions>();
  CLI::App* list =
      token->add_subcommand("list", "Every token's name, role, creation and revocation time");
  list->add_option("--db", l->db, "The atlas file")->type_name("ATLAS")->required();
  list->callback([l, &runner] { runner = [l] { return runTokenList(*l); }; });

  auto r = std::make_shared<TokenRevokeOptions>();
  CLI::App* revoke =
      token->add_subcommand("revoke", "Revoke a token by name: atlasd refuses it from then on");
  revoke->add_option("--db", r->db, "The atlas file")->type_name("ATLAS")->required();
  revoke->add_option("--name", r->name, "The token's name")->type_name("NAME")->required();
  revoke->callback([r, &runner] { runner = [r] { return runTokenRevoke(*r); }; });
}

}  // namespace ta::tools
