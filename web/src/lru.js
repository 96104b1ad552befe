// A bounded map that forgets its least recently used entries: the 3D view's
// cache of loaded meshes (view3d.js). `get` and `set` make an entry the most
// recent; past `limit` entries, `set` evicts from the least recent end every
// entry that `canEvict(key, value)` allows and hands it to `onEvict(key,
// value)` (which frees what it holds). Entries in use (the meshes shown) are
// kept even past the limit, so the cache holds at most max(limit, in use).

export class LruCache {
  constructor(limit, { onEvict = () => {}, canEvict = () => true } = {}) {
    if (!(Number.isInteger(limit) && limit >= 1))
      throw new RangeError(`LruCache: limit ${limit} is not a positive integer`);
    this.limit = limit;
    this.onEvict = onEvict;
    this.canEvict = canEvict;
    this.entries = new Map(); // insertion order: least recent first
  }

  get size() {
    return this.entries.size;
  }

  has(key) {
    return this.entries.has(key);
  }

  keys() {
    return [...this.entries.keys()];
  }

  get(key) {
    if (!this.entries.has(key)) return undefined;
    const value = this.entries.get(key);
    this.entries.delete(key);
    this.entries.set(key, value);
    return value;
  }

  set(key, value) {
    this.entries.delete(key);
    this.entries.set(key, value);
    this.evict();
  }

  // Removes `key` without handing it to onEvict (the caller keeps it).
  delete(key) {
    return this.entries.delete(key);
  }

  // A smaller or larger limit, applied at once.
  setLimit(limit) {
    if (!(Number.isInteger(limit) && limit >= 1))
      throw new RangeError(`LruCache: limit ${limit} is not a positive integer`);
    this.limit = limit;
    this.evict();
  }

  evict() {
    for (const [key, value] of this.entries) {
      if (this.entries.size <= this.limit) break;
      if (!this.canEvict(key, value)) continue;
      this.entries.delete(key);
      this.onEvict(key, value);
    }
  }
}
