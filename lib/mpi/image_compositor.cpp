#include "lib/mpi/image_compositor.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <string>

#include "format/error.h"
#include "lib/image/composite.h"

namespace octvol::mpi {

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kTagPiece = 11, kTagFold = 12, kTagSwap = 13;

// A rectangle of pixels, [x0, x1) x [y0, y1).
struct Rect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x0 >= x1 || y0 >= y1; }
  size_t pixels() const { return empty() ? 0 : size_t(x1 - x0) * size_t(y1 - y0); }
};

// The bounding rectangle of the pixels with any channel not zero.
Rect coverage(const Image& im) {
  const int w = int(im.width()), h = int(im.height());
  Rect r{w, h, 0, 0};
  for (int y = 0; y < h; ++y) {
    const float* row = im.pixel(0, uint32_t(y));
    int first = -1, last = -1;
    for (int x = 0; x < w; ++x) {
      const float* p = row + 4 * x;
      if (p[0] != 0 || p[1] != 0 || p[2] != 0 || p[3] != 0) {
        if (first < 0) first = x;
        last = x;
      }
    }
    if (first < 0) continue;
    r.x0 = std::min(r.x0, first), r.x1 = std::max(r.x1, last + 1);
    r.y0 = std::min(r.y0, y), r.y1 = std::max(r.y1, y + 1);
  }
  return r.empty() ? Rect{} : r;
}

int bandStart(int height, int band, int bands) { return int(int64_t(height) * band / bands); }

Rect intersect(const Rect& a, int y0, int y1) {
  Rect r = a;
  r.y0 = std::max(r.y0, y0), r.y1 = std::min(r.y1, y1);
  return r.empty() ? Rect{} : r;
}

void combine(float* front, const float* behind, size_t pixels, bool maximum) {
  if (maximum)
    combineMaximum(front, behind, pixels);
  else
    compositeUnder(front, behind, pixels);
}

int sendCount(size_t floats) {
  OCTVOL_CHECK(floats <= size_t(std::numeric_limits<int>::max()));
  return int(floats);
}

// Every rank's finished rows [lo, hi) (`mine`, full width) go to rank 0's `whole`;
// rank 0 learns each rank's rows first.
void gatherRows(MPI_Comm comm, int rank, int ranks, int lo, int hi, const float* mine, int width,
                Image& whole, CompositeStats& st) {
  std::vector<int> spans(static_cast<size_t>(ranks) * 2);
  const int span[2] = {lo, hi};
  MPI_Allgather(span, 2, MPI_INT, spans.data(), 2, MPI_INT, comm);
  const size_t rowFloats = size_t(width) * 4;
  std::vector<int> counts(static_cast<size_t>(ranks)), displs(static_cast<size_t>(ranks));
  for (size_t r = 0; r < size_t(ranks); ++r) {
    counts[r] = sendCount(size_t(spans[2 * r + 1] - spans[2 * r]) * rowFloats);
    displs[r] = sendCount(size_t(spans[2 * r]) * rowFloats);
  }
  const int count = counts[size_t(rank)];
  if (rank != 0 && count > 0) st.bytesSent += uint64_t(count) * 4, ++st.messages;
  MPI_Gatherv(mine, count, MPI_FLOAT, rank == 0 ? whole.data().data() : nullptr, counts.data(),
              displs.data(), MPI_FLOAT, 0, comm);
}

}  // namespace

// Buffers kept from frame to frame: a fresh buffer of an image's size costs a page
// fault per 4 KiB on first touch, which on this project's VM made compositing a
// 2048^2 frame 10x slower than the copying itself.
struct ImageCompositor::Scratch {
  std::vector<std::vector<float>> out, in;  // direct send: pieces to and from each rank
  std::vector<float> band, cur, other;      // the band or region composited, the partner's
};

namespace {

void directSend(MPI_Comm comm, int rank, int ranks, const Image& part, ImageCompositor::Scratch& sc,
                const std::vector<int>& order, bool maximum, Image& whole, CompositeStats& st) {
  const int w = int(part.width()), h = int(part.height());
  const Rect mine = coverage(part);
  std::vector<std::array<int, 4>> rects(static_cast<size_t>(ranks));
  const std::array<int, 4> m{mine.x0, mine.y0, mine.x1, mine.y1};
  MPI_Allgather(m.data(), 4, MPI_INT, rects.data(), 4, MPI_INT, comm);
  auto rectOf = [&](int r) {
    const auto& a = rects[size_t(r)];
    return Rect{a[0], a[1], a[2], a[3]};
  };
  std::vector<int> rows(static_cast<size_t>(ranks) + 1);
  for (int b = 0; b <= ranks; ++b) rows[size_t(b)] = bandStart(h, b, ranks);
  const int lo = rows[size_t(rank)], hi = rows[size_t(rank) + 1];

  // Pieces of other bands go to their owners; pieces of this band come in.
  std::vector<std::vector<float>>&out = sc.out, &in = sc.in;
  out.resize(static_cast<size_t>(ranks));
  in.resize(static_cast<size_t>(ranks));
  std::vector<MPI_Request> requests;
  for (int b = 0; b < ranks; ++b) {
    if (b == rank) continue;
    const Rect p = intersect(mine, rows[size_t(b)], rows[size_t(b) + 1]);
    if (p.empty()) continue;
    std::vector<float>& buf = out[size_t(b)];
    buf.resize(p.pixels() * 4);
    const size_t rowFloats = size_t(p.x1 - p.x0) * 4;
    for (int y = p.y0; y < p.y1; ++y)
      std::memcpy(buf.data() + size_t(y - p.y0) * rowFloats,
                  part.pixel(uint32_t(p.x0), uint32_t(y)), rowFloats * sizeof(float));
    requests.emplace_back();
    MPI_Isend(buf.data(), sendCount(buf.size()), MPI_FLOAT, b, kTagPiece, comm, &requests.back());
    st.bytesSent += buf.size() * sizeof(float);
    ++st.messages;
  }
  for (int r = 0; r < ranks; ++r) {
    if (r == rank) continue;
    const Rect p = intersect(rectOf(r), lo, hi);
    if (p.empty()) continue;
    in[size_t(r)].resize(p.pixels() * 4);
    requests.emplace_back();
    MPI_Irecv(in[size_t(r)].data(), sendCount(in[size_t(r)].size()), MPI_FLOAT, r, kTagPiece, comm,
              &requests.back());
  }
  MPI_Waitall(int(requests.size()), requests.data(), MPI_STATUSES_IGNORE);

  // This band, composited from transparent in the parts' order.
  std::vector<float>& band = sc.band;
  band.assign(size_t(hi - lo) * w * 4, 0.0f);
  for (int r : order) {
    const Rect p = intersect(rectOf(r), lo, hi);
    if (p.empty()) continue;
    const size_t cols = size_t(p.x1 - p.x0);
    for (int y = p.y0; y < p.y1; ++y) {
      const float* src = r == rank ? part.pixel(uint32_t(p.x0), uint32_t(y))
                                   : in[size_t(r)].data() + size_t(y - p.y0) * cols * 4;
      combine(band.data() + (size_t(y - lo) * w + size_t(p.x0)) * 4, src, cols, maximum);
    }
    st.pixelsComposited += p.pixels();
  }
  gatherRows(comm, rank, ranks, lo, hi, band.data(), w, whole, st);
}

void binarySwap(MPI_Comm comm, int rank, int ranks, const Image& part, ImageCompositor::Scratch& sc,
                const std::vector<int>& order, bool maximum, Image& whole, CompositeStats& st) {
  const int w = int(part.width()), h = int(part.height());
  const size_t rowFloats = size_t(w) * 4;
  int pow2 = 1;
  while (pow2 * 2 <= ranks) pow2 *= 2;
  const int extra = ranks - pow2;
  int pos = 0;
  while (order[size_t(pos)] != rank) ++pos;
  // The P participants in order: the front rank of each folded pair, then the rest.
  auto participant = [&](int j) {
    return j < extra ? order[size_t(2 * j)] : order[size_t(j + extra)];
  };

  std::vector<float>& cur = sc.cur;
  cur.assign(part.data().begin(), part.data().end());
  int lo = 0, hi = 0;  // the rows this rank ends with
  bool active = true;
  int j = pos - extra;
  if (pos < 2 * extra) {
    j = pos / 2;
    if (pos % 2 == 1) {
      // Folded: the whole image to the neighbour in front, and nothing more to do.
      MPI_Send(cur.data(), sendCount(cur.size()), MPI_FLOAT, order[size_t(pos - 1)], kTagFold,
               comm);
      st.bytesSent += cur.size() * sizeof(float);
      ++st.messages;
      active = false;
    } else {
      std::vector<float>& behind = sc.other;
      behind.resize(cur.size());
      MPI_Recv(behind.data(), sendCount(behind.size()), MPI_FLOAT, order[size_t(pos + 1)], kTagFold,
               comm, MPI_STATUS_IGNORE);
      combine(cur.data(), behind.data(), size_t(w) * h, maximum);
      st.pixelsComposited += size_t(w) * h;
    }
  }
  if (active) {
    hi = h;
    std::vector<float>& theirs = sc.other;
    for (int bit = 1; bit < pow2; bit <<= 1) {
      const int partnerJ = j ^ bit;
      const int partner = participant(partnerJ);
      const int mid = lo + (hi - lo) / 2;
      const bool keepLow = (j & bit) == 0;
      const int k0 = keepLow ? lo : mid, k1 = keepLow ? mid : hi;
      const int g0 = keepLow ? mid : lo, g1 = keepLow ? hi : mid;
      theirs.resize(size_t(k1 - k0) * rowFloats);
      const size_t give = size_t(g1 - g0) * rowFloats;
      MPI_Sendrecv(cur.data() + size_t(g0) * rowFloats, sendCount(give), MPI_FLOAT, partner,
                   kTagSwap, theirs.data(), sendCount(theirs.size()), MPI_FLOAT, partner, kTagSwap,
                   comm, MPI_STATUS_IGNORE);
      st.bytesSent += give * sizeof(float);
      ++st.messages;
      float* kept = cur.data() + size_t(k0) * rowFloats;
      const size_t pixels = size_t(k1 - k0) * w;
      if (j < partnerJ || maximum) {
        combine(kept, theirs.data(), pixels, maximum);  // this rank's group is in front
      } else {
        combine(theirs.data(), kept, pixels, maximum);
        std::memcpy(kept, theirs.data(), pixels * 4 * sizeof(float));
      }
      st.pixelsComposited += pixels;
      lo = k0, hi = k1;
    }
  }
  gatherRows(comm, rank, ranks, lo, hi, cur.data() + size_t(lo) * rowFloats, w, whole, st);
}

}  // namespace

const char* scheduleName(CompositeSchedule s) {
  switch (s) {
    case CompositeSchedule::kAuto:
      return "auto";
    case CompositeSchedule::kDirectSend:
      return "direct-send";
    case CompositeSchedule::kBinarySwap:
      return "binary-swap";
  }
  return "?";
}

CompositeSchedule scheduleNamed(std::string_view name) {
  for (CompositeSchedule s :
       {CompositeSchedule::kAuto, CompositeSchedule::kDirectSend, CompositeSchedule::kBinarySwap})
    if (name == scheduleName(s)) return s;
  throw UsageError("--composite '" + std::string(name) +
                   "': expected auto, direct-send or binary-swap");
}

CompositeSchedule scheduleFor(CompositeSchedule s, int ranks) {
  if (s != CompositeSchedule::kAuto) return s;
  return ranks <= 64 ? CompositeSchedule::kDirectSend : CompositeSchedule::kBinarySwap;
}

ImageCompositor::ImageCompositor(MPI_Comm comm, CompositeSchedule schedule)
    : comm_(comm), schedule_(schedule), scratch_(std::make_unique<Scratch>()) {}

ImageCompositor::~ImageCompositor() = default;

void ImageCompositor::composite(const Image& part, const std::vector<int>& order, bool maximum,
                                Image& whole, CompositeStats& stats) {
  MPI_Comm comm = comm_;
  const CompositeSchedule schedule = schedule_;
  const auto start = Clock::now();
  int rank = 0, ranks = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &ranks);
  OCTVOL_CHECK(int(order.size()) == ranks);
  stats = CompositeStats{};
  if (rank == 0 && (whole.width() != part.width() || whole.height() != part.height()))
    whole = Image(part.width(), part.height());
  if (ranks == 1) {
    whole = part;
  } else if (scheduleFor(schedule, ranks) == CompositeSchedule::kDirectSend) {
    directSend(comm, rank, ranks, part, *scratch_, order, maximum, whole, stats);
  } else {
    binarySwap(comm, rank, ranks, part, *scratch_, order, maximum, whole, stats);
  }
  stats.seconds = std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace octvol::mpi
