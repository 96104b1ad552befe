#pragma once
// What GET /v1/tiles/... keeps between requests: the tile tree and the
// tileset JSON of the atlas's current submaps, and recent tiles' GLB bytes.
// Every entry is keyed by what the database holds (the ETag the answer
// carries: ids, versions and creation times of the submaps it is made of,
// the site, the program version), never by this process's history, so an
// entry is right for any server of the same atlas and a stale one is simply
// never asked for again. Safe to use from several threads.

#include <cstddef>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>

#include "ta/storage/tiles.hpp"

namespace ta::api {

class TileCache {
 public:
  // The tree built for `key`, or nullptr.
  std::shared_ptr<const storage::TileTree> tree(const std::string& key) const {
    std::lock_guard lock(mutex_);
    return tree_key_ == key ? tree_ : nullptr;
  }
  // Keeps one tree: the atlas's current state is the only one asked for.
  void putTree(const std::string& key, std::shared_ptr<const storage::TileTree> tree) {
    std::lock_guard lock(mutex_);
    tree_key_ = key;
    tree_ = std::move(tree);
  }

  // The bytes stored under `etag`, or nothing.
  std::optional<std::string> bytes(const std::string& etag) {
    std::lock_guard lock(mutex_);
    const auto it = index_.find(etag);
    if (it == index_.end()) return std::nullopt;
    lru_.splice(lru_.begin(), lru_, it->second);
    return it->second->second;
  }
  // Stores `bytes` under `etag`, dropping the least recently used entries
  // past kMaxBytes (an answer larger than that is not kept).
  void putBytes(const std::string& etag, const std::string& bytes) {
    std::lock_guard lock(mutex_);
    if (bytes.size() > kMaxBytes || index_.count(etag) != 0) return;
    lru_.emplace_front(etag, bytes);
    index_[etag] = lru_.begin();
    held_ += bytes.size();
    while (held_ > kMaxBytes) {
      held_ -= lru_.back().second.size();
      index_.erase(lru_.back().first);
      lru_.pop_back();
    }
  }

  // Forgets the tree (a change notice named a submap or the site: the
  // atlas's current state is another one now).
  void dropTree() {
    std::lock_guard lock(mutex_);
    tree_key_.clear();
    tree_.reset();
  }
  // Forgets everything.
  void clear() {
    std::lock_guard lock(mutex_);
    tree_key_.clear();
    tree_.reset();
    lru_.clear();
    index_.clear();
    held_ = 0;
  }

  static constexpr std::size_t kMaxBytes = std::size_t{64} << 20;

 private:
  mutable std::mutex mutex_;
  std::string tree_key_;
  std::shared_ptr<const storage::TileTree> tree_;
  using Entry = std::pair<std::string, std::string>;
  std::list<Entry> lru_;
  std::unordered_map<std::string, std::list<Entry>::iterator> index_;
  std::size_t held_ = 0;
};

}  // namespace ta::api
