#include "submap_json_cache.hpp"

#include <utility>

namespace ta::api {

SubmapJsonCache::SubmapJsonCache(std::size_t max_bytes) : max_bytes_(max_bytes) {}

std::vector<SubmapJsonCache::Text> SubmapJsonCache::find(
    const std::vector<storage::SubmapKey>& keys) const {
  std::vector<Text> out(keys.size());
  std::lock_guard lock(mu_);
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (const auto it = texts_.find(keys[i]); it != texts_.end()) out[i] = it->second;
  }
  return out;
}

void SubmapJsonCache::put(const storage::SubmapKey& key, Text text) {
  const std::size_t size = text->size();
  std::lock_guard lock(mu_);
  if (!texts_.emplace(key, std::move(text)).second) return;  // another thread made it too
  order_.push_back(key);
  bytes_ += size;
  while (bytes_ > max_bytes_ && !order_.empty()) {
    // A key dropped since (drop) is in the order still, not in the texts.
    if (const auto it = texts_.find(order_.front()); it != texts_.end()) {
      bytes_ -= it->second->size();
      texts_.erase(it);
    }
    order_.pop_front();
  }
}

void SubmapJsonCache::drop(SubmapId id) {
  std::lock_guard lock(mu_);
  std::erase_if(texts_, [&](const auto& entry) {
    if (entry.first.id != id) return false;
    bytes_ -= entry.second->size();
    return true;
  });
  std::erase_if(order_, [&](const storage::SubmapKey& k) { return k.id == id; });
}

void SubmapJsonCache::clear() {
  std::lock_guard lock(mu_);
  texts_.clear();
  order_.clear();
  bytes_ = 0;
}

}  // namespace ta::api
