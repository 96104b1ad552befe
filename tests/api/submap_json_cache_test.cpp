#include "submap_json_cache.hpp"

#include <catch2/catch.hpp>
#include <memory>
#include <string>

namespace {

ta::api::SubmapJsonCache::Text text(const std::string& s) {
  return std::make_shared<const std::string>(s);
}

}  // namespace

TEST_CASE(
    "the submap JSON cache forgets every version of a submap a change notice names and keeps the "
    "others, and keeps to its size after") {
  using ta::storage::SubmapKey;
  ta::api::SubmapJsonCache cache(12);
  const SubmapKey a1{ta::SubmapId{1}, 1, 10}, a2{ta::SubmapId{1}, 2, 20}, b{ta::SubmapId{2}, 1, 10};
  cache.put(a1, text("aaaa"));
  cache.put(a2, text("bbbb"));
  cache.put(b, text("cccc"));
  cache.drop(ta::SubmapId{1});
  auto found = cache.find({a1, a2, b});
  CHECK(found[0] == nullptr);
  CHECK(found[1] == nullptr);
  REQUIRE(found[2] != nullptr);
  CHECK(*found[2] == "cccc");
  // What was dropped no longer counts against the size: two more fit.
  const SubmapKey c{ta::SubmapId{3}, 1, 10}, d{ta::SubmapId{4}, 1, 10};
  cache.put(c, text("dddd"));
  cache.put(d, text("eeee"));
  found = cache.find({b, c, d});
  CHECK(found[0] != nullptr);
  CHECK(found[1] != nullptr);
  CHECK(found[2] != nullptr);
  // One more pushes out the oldest kept.
  cache.put(SubmapKey{ta::SubmapId{5}, 1, 10}, text("ffff"));
  CHECK(cache.find({b})[0] == nullptr);
  cache.clear();
  CHECK(cache.find({c})[0] == nullptr);
}
