#pragma once
// The JSON text of submap records (submapJson, dumped), kept by their
// storage::SubmapKey, so that a region query reads only the keys of its page
// and the text of a record is made once per version. The keys come from the
// database with each page, so the cache decides nothing: an entry is the
// text of exactly that state of the record, whichever server changed it, and
// several servers sharing one database answer alike.

#include <cstddef>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "ta/storage/records.hpp"

namespace ta::api {

class SubmapJsonCache {
 public:
  using Text = std::shared_ptr<const std::string>;

  // Holds texts of at most about `max_bytes` in all; past it the oldest
  // entries go first.
  explicit SubmapJsonCache(std::size_t max_bytes = kDefaultMaxBytes);

  // For each key, its text, or null when it is not kept (one lock for all).
  std::vector<Text> find(const std::vector<storage::SubmapKey>& keys) const;
  // Keeps `text` as the text of `key`.
  void put(const storage::SubmapKey& key, Text text);
  // Forgets every text of submap `id` (a change notice named it), or all.
  void drop(SubmapId id);
  void clear();

  // 10,000 records of about 2 kB, with room.
  static constexpr std::size_t kDefaultMaxBytes = 64 << 20;

 private:
  struct Hash {
    std::size_t operator()(const storage::SubmapKey& k) const {
      std::size_t h = std::hash<std::int64_t>()(k.id.value);
      h = h * 1000003u ^ std::hash<std::int64_t>()(k.version);
      return h * 1000003u ^ std::hash<std::int64_t>()(k.updated_at_ms);
    }
  };
  const std::size_t max_bytes_;
  mutable std::mutex mu_;
  std::unordered_map<storage::SubmapKey, Text, Hash> texts_;
  std::deque<storage::SubmapKey> order_;  // first kept, first dropped
  std::size_t bytes_ = 0;
};

}  // namespace ta::api
