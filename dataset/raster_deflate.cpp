#include "dataset/raster_deflate.hpp"

#include <libdeflate.h>

#include <algorithm>
#include <cstring>
#include <vector>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace raygate::dataset {
namespace {

// RFC 1951 alphabets.
constexpr int kLitLenSymbols = 286;  // 0-255 literals, 256 end of block, 257-285 lengths
constexpr int kEndOfBlock = 256;
constexpr int kDistSymbols = 30;
constexpr int kCodeLenSymbols = 19;
constexpr int kMaxCodeBits = 15;
constexpr int kMaxCodeLenBits = 7;
constexpr size_t kMinMatch = 3, kMaxMatch = 258, kWindow = 32768;

constexpr uint16_t kLengthBase[29] = {3,  4,  5,  6,  7,  8,  9,  10, 11,  13,  15,  17,  19,  23, 27,
                                      31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
constexpr uint8_t kLengthExtra[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                                      2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
constexpr uint16_t kDistBase[30] = {1,   2,   3,   4,   5,   7,    9,    13,   17,   25,
                                    33,  49,  65,  97,  129, 193,  257,  385,  513,  769,
                                    1025, 1537, 2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577};
constexpr uint8_t kDistExtra[30] = {0, 0, 0, 0, 1, 1, 2, 2,  3,  3,  4,  4,  5,  5,  6,
                                    6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13};
constexpr uint8_t kCodeLenOrder[kCodeLenSymbols] = {16, 17, 18, 0, 8,  7, 9,  6, 10, 5,
                                                    11, 4,  12, 3, 13, 2, 14, 1, 15};

// A length or distance as its symbol plus extra bits.
struct Coded {
  uint16_t symbol = 0;
  uint8_t extra_bits = 0;
  uint16_t extra = 0;
};

struct LengthTable {
  Coded of[kMaxMatch + 1];
  LengthTable() {
    for (int s = 0; s < 29; ++s) {
      const int end = s + 1 < 29 ? kLengthBase[s + 1] : kMaxMatch + 1;
      for (int len = kLengthBase[s]; len < end && len <= int(kMaxMatch); ++len)
        of[len] = {uint16_t(257 + s), kLengthExtra[s], uint16_t(len - kLengthBase[s])};
    }
    of[kMaxMatch] = {285, 0, 0};  // 258 has its own symbol (227 + 31 would also fit 284)
  }
};
const LengthTable kLengths;

Coded distance_code(size_t d) {
  int s = kDistSymbols - 1;
  while (kDistBase[s] > d) --s;
  return {uint16_t(s), kDistExtra[s], uint16_t(d - kDistBase[s])};
}

// Moffat and Katajainen's in-place minimum-redundancy code: `a` holds m >= 2 weights in
// ascending order and receives the code length of each.
void minimum_redundancy(uint32_t* a, int m) {
  a[0] += a[1];
  int root = 0, leaf = 2;
  for (int next = 1; next < m - 1; ++next) {
    if (leaf >= m || a[root] < a[leaf]) {
      a[next] = a[root];
      a[root++] = next;
    } else {
      a[next] = a[leaf++];
    }
    if (leaf >= m || (root < next && a[root] < a[leaf])) {
      a[next] += a[root];
      a[root++] = next;
    } else {
      a[next] += a[leaf++];
    }
  }
  a[m - 2] = 0;
  for (int next = m - 3; next >= 0; --next) a[next] = a[a[next]] + 1;
  int avail = 1, used = 0, depth = 0, root2 = m - 2, next = m - 1;
  while (avail > 0) {
    while (root2 >= 0 && int(a[root2]) == depth) {
      ++used;
      --root2;
    }
    while (avail > used) {
      a[next--] = depth;
      --avail;
    }
    avail = 2 * used;
    ++depth;
    used = 0;
  }
}

// Code lengths (at most `limit` bits) for symbols 0..n-1 from their frequencies. Always
// a complete code over at least two symbols (inflaters reject incomplete ones).
void huffman_lengths(const uint32_t* freq, int n, int limit, uint8_t* lengths) {
  int syms[kLitLenSymbols];
  int m = 0;
  for (int s = 0; s < n; ++s)
    if (freq[s]) syms[m++] = s;
  std::fill(lengths, lengths + n, 0);
  if (m < 2) {  // pad with unused symbols: two codes of one bit
    for (int s = 0; s < n && m < 2; ++s)
      if (m == 0 || syms[0] != s) syms[m++] = s;
    lengths[syms[0]] = lengths[syms[1]] = 1;
    return;
  }
  uint64_t keys[kLitLenSymbols];  // ascending frequency, then symbol
  for (int i = 0; i < m; ++i) keys[i] = uint64_t(freq[syms[i]]) << 9 | uint64_t(syms[i]);
  std::sort(keys, keys + m);
  uint32_t depth[kLitLenSymbols];
  for (int i = 0; i < m; ++i) {
    syms[i] = int(keys[i] & 0x1ff);
    depth[i] = uint32_t(keys[i] >> 9);
  }
  minimum_redundancy(depth, m);
  int count[kLitLenSymbols + 1] = {};
  for (int i = 0; i < m; ++i) ++count[std::min<int>(depth[i], limit)];
  // Clamping lengths over-fills the code space; give it back by lengthening short codes.
  uint32_t total = 0;
  for (int l = 1; l <= limit; ++l) total += uint32_t(count[l]) << (limit - l);
  while (total > (1u << limit)) {
    --count[limit];
    for (int l = limit - 1; l > 0; --l)
      if (count[l]) {
        --count[l];
        count[l + 1] += 2;
        break;
      }
    --total;
  }
  int i = 0;  // least frequent symbols get the longest codes
  for (int l = limit; l >= 1; --l)
    for (int k = 0; k < count[l]; ++k) lengths[syms[i++]] = uint8_t(l);
}

struct ByteReversal {
  uint8_t of[256];
  ByteReversal() {
    for (int v = 0; v < 256; ++v) {
      int r = 0;
      for (int b = 0; b < 8; ++b) r |= ((v >> b) & 1) << (7 - b);
      of[v] = uint8_t(r);
    }
  }
};
const ByteReversal kByteReversal;
const uint8_t* const kReversed = kByteReversal.of;

// Canonical codes for the lengths, bit-reversed because deflate packs bits LSB first.
void huffman_codes(const uint8_t* lengths, int n, uint16_t* codes) {
  int count[kMaxCodeBits + 1] = {};
  for (int s = 0; s < n; ++s) ++count[lengths[s]];
  count[0] = 0;
  uint32_t next[kMaxCodeBits + 1] = {};
  uint32_t code = 0;
  for (int b = 1; b <= kMaxCodeBits; ++b) {
    code = (code + count[b - 1]) << 1;
    next[b] = code;
  }
  for (int s = 0; s < n; ++s) {
    const int l = lengths[s];
    if (!l) continue;
    const uint32_t c = next[l]++;
    const uint32_t r = uint32_t(kReversed[c & 0xff]) << 8 | kReversed[c >> 8];  // 16-bit reverse
    codes[s] = uint16_t(r >> (16 - l));
  }
}

// Deflate's LSB-first bit packing, flushed a whole number of bytes at a time with one
// 8-byte store (so the output needs 8 bytes of slack past the stream's end).
struct BitWriter {
  uint8_t* out;
  size_t pos = 0;
  uint64_t buf = 0;
  int count = 0;
  // After a flush up to 56 bits may be added before the next flush.
  inline void add(uint64_t bits, int n) {
    buf |= bits << count;
    count += n;
  }
  inline void flush() {
    std::memcpy(out + pos, &buf, 8);
    pos += count >> 3;
    buf >>= count & ~7;
    count &= 7;
  }
  void finish() {
    flush();
    if (count) ++pos;
    count = 0;
    buf = 0;
  }
};

inline uint64_t load64(const uint8_t* p) {
  uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}

inline size_t match_length(const uint8_t* a, const uint8_t* b, size_t max) {
  size_t n = 0;
#if defined(__AVX2__)
  while (n + 32 <= max) {
    const uint32_t eq = uint32_t(_mm256_movemask_epi8(_mm256_cmpeq_epi8(
        _mm256_loadu_si256((const __m256i*)(a + n)), _mm256_loadu_si256((const __m256i*)(b + n)))));
    if (eq != 0xffffffffu) return n + size_t(__builtin_ctz(~eq));
    n += 32;
  }
#endif
  while (n + 8 <= max) {
    const uint64_t x = load64(a + n) ^ load64(b + n);
    if (x) return n + (__builtin_ctzll(x) >> 3);
    n += 8;
  }
  while (n < max && a[n] == b[n]) ++n;
  return n;
}

// Symbol counts of a parse.
struct Counts {
  uint32_t literal[4][257];  // four tables, so repeated bytes do not wait on each other; 256: padding
  uint32_t length[kMaxMatch + 1];
  uint32_t dist[kDistSymbols];
};

#if defined(__AVX2__)
// Bit k: byte a[k] equals byte b[k], k < 64.
inline uint64_t equal_mask(const uint8_t* a, const uint8_t* b) {
#if defined(__AVX512BW__)
  return _mm512_cmpeq_epi8_mask(_mm512_loadu_si512(a), _mm512_loadu_si512(b));
#else
  const __m256i lo = _mm256_cmpeq_epi8(_mm256_loadu_si256((const __m256i*)a), _mm256_loadu_si256((const __m256i*)b));
  const __m256i hi = _mm256_cmpeq_epi8(_mm256_loadu_si256((const __m256i*)(a + 32)),
                                       _mm256_loadu_si256((const __m256i*)(b + 32)));
  return uint64_t(uint32_t(_mm256_movemask_epi8(lo))) | uint64_t(uint32_t(_mm256_movemask_epi8(hi))) << 32;
#endif
}

// Length of the run of set bits of e from bit k; 64 - k means it reaches the window end.
inline size_t ones_from(uint64_t e, size_t k) {
  const uint64_t x = ~(e >> k);
  return x ? size_t(__builtin_ctzll(x)) : 64;
}
#endif

// Greedy parse of p[0, n), reported to a sink: sink.literals(begin, end) for a run of
// literals p[begin, end), sink.match(length, far) for a match at distance d2 (far) or d1.
// The rule at each position: take the longer of the two candidate matches (the nearer on
// ties) when it has at least kMinMatch bytes, else a literal. The SIMD path applies the
// same rule 64 positions at a time, so every build gives the same stream.
template <typename Sink>
void greedy_parse(const uint8_t* __restrict p, const size_t n, const size_t d1, const size_t d2, const bool simd,
                  Sink& sink) {
  size_t run_start = 0;
  // The rule, given both candidates' lengths at i; returns the next position.
  const auto take = [&](size_t i, size_t len1, size_t len2) -> size_t {
    const bool far = len2 > len1;
    const size_t len = far ? len2 : len1;
    if (len < kMinMatch) return i + 1;  // stays in the literal run
    if (i > run_start) sink.literals(run_start, i);
    sink.match(len, far);
    run_start = i + len;
    return i + len;
  };
  size_t i = 0;
  [[maybe_unused]] const size_t simd_from = std::max(d1, d2);
  while (i < n) {
#if defined(__AVX2__)
    if (simd && i >= simd_from && i + 64 <= n) {
      // The window [i, i + 64): its masks settle every position below i + 62 (where a
      // 3-byte match is still visible).
      const uint8_t* a = p + i;
      const uint64_t e1 = equal_mask(a, a - d1);
      const uint64_t e2 = d2 ? equal_mask(a, a - d2) : 0;
      const uint64_t starts = ((e1 & (e1 >> 1) & (e1 >> 2)) | (e2 & (e2 >> 1) & (e2 >> 2))) & ((uint64_t(1) << 62) - 1);
      size_t k = 0;
      for (;;) {
        const uint64_t s = starts & (~uint64_t(0) << k);
        if (!s) {
          k = 62;
          break;
        }
        k = __builtin_ctzll(s);
        const size_t at = i + k, max = std::min(kMaxMatch, n - at);
        size_t len1 = ones_from(e1, k), len2 = ones_from(e2, k);
        // A run to the window's end goes on past it: extend from there.
        if (len1 == 64 - k) len1 += match_length(a + 64, a + 64 - d1, max - len1);
        if (len2 == 64 - k && d2) len2 += match_length(a + 64, a + 64 - d2, max - len2);
        k = take(at, std::min(len1, max), std::min(len2, max)) - i;
        if (k >= 62) break;
      }
      i += k;
      continue;
    }
#endif
    const size_t max = std::min(kMaxMatch, n - i);
    const size_t len1 = i >= d1 ? match_length(p + i, p + i - d1, max) : 0;
    const size_t len2 = d2 && i >= d2 ? match_length(p + i, p + i - d2, max) : 0;
    i = take(i, len1, len2);
  }
  if (n > run_start) sink.literals(run_start, n);
}

// The dynamic-Huffman sink: items (a literal run, bit 31 clear: its length; or a match,
// bit 31 set, length in bits 0-8, distance in bits 9-24) and symbol counts.
struct Tally {
  const uint8_t* p;
  size_t d1, d2;
  uint16_t sym1, sym2;
  uint32_t* out;
  Counts& counts;

  void literals(size_t begin, size_t end) {
    // Four bytes a step, past-the-run ones counted in slot 256: runs are mostly short,
    // and a loop tail would mispredict.
    const uint8_t* last = p + end - 1;
    for (const uint8_t* q = p + begin; q <= last; q += 4) {
      ++counts.literal[0][*q];
      ++counts.literal[1][q + 1 <= last ? q[1] : 256];
      ++counts.literal[2][q + 2 <= last ? q[2] : 256];
      ++counts.literal[3][q + 3 <= last ? q[3] : 256];
    }
    *out++ = uint32_t(end - begin);
  }
  void match(size_t len, bool far) {
    *out++ = 0x80000000u | uint32_t(len) | uint32_t(far ? d2 : d1) << 9;
    ++counts.length[len];
    ++counts.dist[far ? sym2 : sym1];
  }
};

// Deflate's fixed Huffman codes (RFC 1951 3.2.6), bit-reversed for LSB-first packing,
// lengths and distances with their extra bits appended.
uint32_t reversed(uint32_t code, int bits) {
  uint32_t r = 0;
  for (int b = 0; b < bits; ++b) r |= ((code >> b) & 1u) << (bits - 1 - b);
  return r;
}

struct FixedCodes {
  uint32_t literal[257];  // code | bits << 16; 256: nothing (past a literal run)
  uint32_t length[kMaxMatch + 1];
  uint8_t length_bits[kMaxMatch + 1];
  FixedCodes() {
    for (int v = 0; v < 256; ++v)
      literal[v] = v < 144 ? reversed(0x30 + v, 8) | 8u << 16 : reversed(0x190 + v - 144, 9) | 9u << 16;
    literal[256] = 0;
    for (size_t len = kMinMatch; len <= kMaxMatch; ++len) {
      const Coded& c = kLengths.of[len];
      const int bits = c.symbol < 280 ? 7 : 8;
      const uint32_t code = c.symbol < 280 ? reversed(c.symbol - 256, 7) : reversed(0xC0 + c.symbol - 280, 8);
      length[len] = code | uint32_t(c.extra) << bits;
      length_bits[len] = uint8_t(bits + c.extra_bits);
    }
  }
};
const FixedCodes kFixed;

// The fixed-Huffman sink: writes the stream as the parse goes (one pass, no counts), and
// gives up once the output is no smaller than `limit`.
struct FixedCoder {
  const uint8_t* p;
  BitWriter w;
  uint64_t dist[2];  // near, far: the 5-bit code with its extra bits
  int dist_bits[2];
  size_t limit;
  bool full = false;

  void literals(size_t begin, size_t end) {
    if (full) return;
    const uint8_t* last = p + end - 1;
    for (const uint8_t* q = p + begin; q <= last; q += 3) {  // three literals (<= 27 bits) per flush
      const uint32_t a = kFixed.literal[*q], b = kFixed.literal[q + 1 <= last ? q[1] : 256],
                     c = kFixed.literal[q + 2 <= last ? q[2] : 256];
      const int la = a >> 16, lb = b >> 16;
      w.add(uint64_t(a & 0xffff) | uint64_t(b & 0xffff) << la | uint64_t(c & 0xffff) << (la + lb), la + lb + int(c >> 16));
      w.flush();
      if (w.pos > limit) {  // noise: not worth it
        full = true;
        return;
      }
    }
  }
  void match(size_t len, bool far) {
    if (full) return;
    w.add(kFixed.length[len] | dist[far] << kFixed.length_bits[len], kFixed.length_bits[len] + dist_bits[far]);
    w.flush();
    full = w.pos > limit;  // (a 3-byte match at a far distance costs 25 bits)
  }
};

// Per-thread scratch: the items of a parse and its counts.
struct Parse {
  std::vector<uint32_t> items;
  uint32_t* end = nullptr;
  Counts counts;
  uint32_t litlen_freq[kLitLenSymbols];
  uint32_t dist_freq[kDistSymbols];

  const uint32_t* begin() const { return items.data(); }

  void run(const uint8_t* p, size_t n, size_t d1, size_t d2, bool simd) {
    if (items.size() < n + 1) items.resize(n + 1);  // at most one item per byte
    std::memset(&counts, 0, sizeof counts);
    Tally tally{p, d1, d2, distance_code(d1).symbol, distance_code(d2 ? d2 : d1).symbol, items.data(), counts};
    greedy_parse(p, n, d1, d2, simd, tally);
    end = tally.out;
    for (int s = 0; s < 256; ++s)
      litlen_freq[s] = counts.literal[0][s] + counts.literal[1][s] + counts.literal[2][s] + counts.literal[3][s];
    std::fill(litlen_freq + 256, litlen_freq + kLitLenSymbols, 0);
    for (size_t len = kMinMatch; len <= kMaxMatch; ++len) litlen_freq[kLengths.of[len].symbol] += counts.length[len];
    ++litlen_freq[kEndOfBlock];
    std::copy(std::begin(counts.dist), std::end(counts.dist), dist_freq);
  }
};

struct Tree {
  uint8_t lengths[kLitLenSymbols];
  uint16_t codes[kLitLenSymbols];
};

}  // namespace

size_t raster_deflate_bound(size_t n) { return n + 8; }

namespace {

// The zlib stream around a deflate block: two header bytes, and the big-endian Adler-32 of
// the input after the block (written at out + pos; returns the stream's length).
void put_zlib_header(uint8_t* out) {
  out[0] = 0x78;  // deflate, 32 KiB window
  out[1] = 0x01;  // fastest level; (0x78 * 256 + 0x01) % 31 == 0
}

size_t put_zlib_trailer(const uint8_t* in, size_t n, uint8_t* out, size_t pos) {
  const uint32_t adler = libdeflate_adler32(1, in, n);
  out[pos++] = uint8_t(adler >> 24);
  out[pos++] = uint8_t(adler >> 16);
  out[pos++] = uint8_t(adler >> 8);
  out[pos++] = uint8_t(adler);
  return pos;
}

size_t encode(const uint8_t* in, size_t n, size_t pixel_bytes, size_t row_bytes, uint8_t* out, size_t capacity,
              bool simd) {
  if (n < 16 || pixel_bytes == 0 || pixel_bytes > kWindow || capacity < n) return 0;
  const size_t d1 = pixel_bytes;
  const size_t d2 = row_bytes > d1 && row_bytes <= kWindow ? row_bytes : 0;
  thread_local Parse parse;
  parse.run(in, n, d1, d2, simd);

  Tree lit{}, dist{}, cl{};
  huffman_lengths(parse.litlen_freq, kLitLenSymbols, kMaxCodeBits, lit.lengths);
  huffman_lengths(parse.dist_freq, kDistSymbols, kMaxCodeBits, dist.lengths);
  huffman_codes(lit.lengths, kLitLenSymbols, lit.codes);
  huffman_codes(dist.lengths, kDistSymbols, dist.codes);

  // The two trees' code lengths, run-length coded with the code-length alphabet.
  int hlit = kLitLenSymbols, hdist = kDistSymbols;
  while (hlit > 257 && !lit.lengths[hlit - 1]) --hlit;
  while (hdist > 1 && !dist.lengths[hdist - 1]) --hdist;
  uint8_t all[kLitLenSymbols + kDistSymbols];
  std::memcpy(all, lit.lengths, hlit);
  std::memcpy(all + hlit, dist.lengths, hdist);
  const int total = hlit + hdist;
  struct ClItem {
    uint8_t symbol, extra;
  };
  ClItem cl_items[kLitLenSymbols + kDistSymbols];
  int ncl = 0;
  uint32_t cl_freq[kCodeLenSymbols] = {};
  auto emit = [&](int symbol, int extra) {
    cl_items[ncl++] = {uint8_t(symbol), uint8_t(extra)};
    ++cl_freq[symbol];
  };
  for (int i = 0; i < total;) {
    const uint8_t l = all[i];
    int run = 1;
    while (i + run < total && all[i + run] == l) ++run;
    i += run;
    if (l == 0) {
      while (run >= 11) {
        const int r = std::min(run, 138);
        emit(18, r - 11);
        run -= r;
      }
      if (run >= 3) {
        emit(17, run - 3);
        run = 0;
      }
    } else {
      emit(l, 0);
      --run;
      while (run >= 3) {
        const int r = std::min(run, 6);
        emit(16, r - 3);
        run -= r;
      }
    }
    while (run-- > 0) emit(l, 0);
  }
  huffman_lengths(cl_freq, kCodeLenSymbols, kMaxCodeLenBits, cl.lengths);
  huffman_codes(cl.lengths, kCodeLenSymbols, cl.codes);
  int hclen = kCodeLenSymbols;
  while (hclen > 4 && !cl.lengths[kCodeLenOrder[hclen - 1]]) --hclen;

  // Exact size first, so incompressible input costs no second pass.
  static constexpr uint8_t kClExtra[kCodeLenSymbols] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
                                                        0, 0, 0, 0, 0, 0, 2, 3, 7};
  uint64_t bits = 3 + 5 + 5 + 4 + 3 * hclen;
  for (int i = 0; i < ncl; ++i) bits += cl.lengths[cl_items[i].symbol] + kClExtra[cl_items[i].symbol];
  for (int s = 0; s < kLitLenSymbols; ++s)
    bits += uint64_t(parse.litlen_freq[s]) * (lit.lengths[s] + (s > kEndOfBlock ? kLengthExtra[s - 257] : 0));
  for (int s = 0; s < kDistSymbols; ++s) bits += uint64_t(parse.dist_freq[s]) * (dist.lengths[s] + kDistExtra[s]);
  const size_t size = 2 + (bits + 7) / 8 + 4;
  if (size >= n || size + 8 > capacity) return 0;  // 8: BitWriter slack

  put_zlib_header(out);
  BitWriter w{out + 2};
  w.add(1, 1);  // final block
  w.add(2, 2);  // dynamic Huffman
  w.add(hlit - 257, 5);
  w.add(hdist - 1, 5);
  w.add(hclen - 4, 4);
  w.flush();
  for (int i = 0; i < hclen; ++i) {
    w.add(cl.lengths[kCodeLenOrder[i]], 3);
    w.flush();
  }
  for (int i = 0; i < ncl; ++i) {
    const int s = cl_items[i].symbol;
    w.add(cl.codes[s], cl.lengths[s]);
    w.add(cl_items[i].extra, kClExtra[s]);
    w.flush();
  }
  uint32_t lit_entry[257];  // code | length << 16; 256: nothing (past a literal run)
  for (int s = 0; s < 256; ++s) lit_entry[s] = lit.codes[s] | uint32_t(lit.lengths[s]) << 16;
  lit_entry[256] = 0;
  uint32_t len_entry[kMaxMatch + 1];  // a length's code with its extra bits appended
  uint8_t len_bits[kMaxMatch + 1];
  for (size_t len = kMinMatch; len <= kMaxMatch; ++len) {
    const Coded& lc = kLengths.of[len];
    len_entry[len] = lit.codes[lc.symbol] | uint32_t(lc.extra) << lit.lengths[lc.symbol];
    len_bits[len] = uint8_t(lit.lengths[lc.symbol] + lc.extra_bits);
  }
  const Coded dc1 = distance_code(d1), dc2 = distance_code(d2 ? d2 : d1);
  // A whole match (<= 48 bits) per flush; distance codes with their extra bits premade.
  const uint64_t dist1 = dist.codes[dc1.symbol] | uint64_t(dc1.extra) << dist.lengths[dc1.symbol];
  const int dist1_bits = dist.lengths[dc1.symbol] + dc1.extra_bits;
  const uint64_t dist2 = dist.codes[dc2.symbol] | uint64_t(dc2.extra) << dist.lengths[dc2.symbol];
  const int dist2_bits = dist.lengths[dc2.symbol] + dc2.extra_bits;
  size_t i = 0;
  for (const uint32_t* it = parse.begin(); it != parse.end; ++it) {
    const uint32_t item = *it;
    if (!(item & 0x80000000u)) {
      const uint8_t* q = in + i;
      const uint8_t* last = q + item - 1;
      for (; q <= last; q += 3) {  // three literals (<= 45 bits) per flush, no loop tail
        const uint32_t a = lit_entry[*q], b = lit_entry[q + 1 <= last ? q[1] : 256],
                       c = lit_entry[q + 2 <= last ? q[2] : 256];
        const int la = a >> 16, lb = b >> 16;
        w.add(uint64_t(a & 0xffff) | uint64_t(b & 0xffff) << la | uint64_t(c & 0xffff) << (la + lb),
              la + lb + int(c >> 16));
        w.flush();
      }
      i += item;
    } else {
      const size_t len = item & 0x1ff, d = (item >> 9) & 0xffff;
      const bool near = d == d1;
      w.add(len_entry[len] | (near ? dist1 : dist2) << len_bits[len], len_bits[len] + (near ? dist1_bits : dist2_bits));
      w.flush();
      i += len;
    }
  }
  w.add(lit.codes[kEndOfBlock], lit.lengths[kEndOfBlock]);
  w.finish();
  size_t pos = 2 + w.pos;
  return put_zlib_trailer(in, n, out, pos);
}

size_t encode_fixed(const uint8_t* in, size_t n, size_t pixel_bytes, size_t row_bytes, uint8_t* out, size_t capacity,
                    bool simd) {
  if (n < 64 || pixel_bytes == 0 || pixel_bytes > kWindow || capacity < n + 8) return 0;
  const size_t d1 = pixel_bytes;
  const size_t d2 = row_bytes > d1 && row_bytes <= kWindow ? row_bytes : 0;
  put_zlib_header(out);
  FixedCoder coder{in, BitWriter{out + 2}, {}, {}, n - 48};
  for (int far = 0; far < 2; ++far) {
    const Coded c = distance_code(far && d2 ? d2 : d1);
    coder.dist[far] = reversed(c.symbol, 5) | uint64_t(c.extra) << 5;
    coder.dist_bits[far] = 5 + c.extra_bits;
  }
  coder.w.add(1, 1);  // final block
  coder.w.add(1, 2);  // fixed Huffman
  greedy_parse(in, n, d1, d2, simd, coder);
  if (coder.full) return 0;
  coder.w.add(0, 7);  // end of block: code 0000000
  coder.w.finish();
  size_t pos = 2 + coder.w.pos;
  if (pos + 4 >= n) return 0;
  return put_zlib_trailer(in, n, out, pos);
}

}  // namespace

size_t raster_deflate(const uint8_t* in, size_t n, size_t pixel_bytes, size_t row_bytes, uint8_t* out,
                      size_t capacity, RasterCoding coding, bool simd) {
  return coding == RasterCoding::Fixed ? encode_fixed(in, n, pixel_bytes, row_bytes, out, capacity, simd)
                                       : encode(in, n, pixel_bytes, row_bytes, out, capacity, simd);
}

}  // namespace raygate::dataset
