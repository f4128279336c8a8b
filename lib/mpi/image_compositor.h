// Sort-last compositing of one frame: every rank holds the partial image of its
// part of the scene (lib/rc/renderer.h, RenderSetup::share); rank 0 ends with the
// whole image, composited in the view's front-to-back order of the parts.
//
// Two schedules, both with each rank compositing only its share of the pixels:
//   direct send   the image is cut into one band of rows per rank; every rank sends
//                 to each band's owner the part of the band its image covers (the
//                 bounding rectangle of its non-empty pixels: a part projects to a
//                 small piece of a large image), and the owner composites the
//                 pieces in order. N - 1 messages per rank at most. The pieces are
//                 composited from transparent in the parts' order, so the result is
//                 bit-identical to compositing the whole images one after another.
//   binary swap   log2 P rounds among P = 2^k ranks: at round r, partners whose
//                 groups of 2^r ranks are adjacent in the order exchange halves of
//                 the rows each still holds and composite the half they keep. With
//                 N not a power of two, the first N - P pairs of neighbours in the
//                 order first fold into one rank each (the back one sends its whole
//                 image to the front one). Each rank sends (1 - 1/P) of an image
//                 in log2 P messages.
// In both, the owners of the final bands then send them to rank 0. MIP partial
// pixels combine by maximum instead; order does not matter for them.
//
// Every rank must call composite() for every frame with the same arguments but its
// own image; it is collective over the compositor's communicator. MPI errors abort the job (MPI's
// default handler): a failure here is a broken network, not a user's mistake.
#pragma once

#include <mpi.h>

#include <cstdint>
#include <memory>
#include <string_view>
#include <vector>

#include "lib/image/image.h"

namespace octvol::mpi {

enum class CompositeSchedule { kAuto, kDirectSend, kBinarySwap };

// "auto", "direct-send", "binary-swap".
const char* scheduleName(CompositeSchedule s);
// Throws UsageError for another name.
CompositeSchedule scheduleNamed(std::string_view name);
// What kAuto takes for `ranks` ranks: direct send up to 64 ranks, binary swap beyond.
// Direct send never sends more bytes than binary swap (a rank sends at most the
// image outside its band, and only what its part covers), but N - 1 messages
// instead of log2 N; by bench/mpi_bench.py's model the messages' latency outweighs
// the bytes saved only beyond about 64 ranks on small images.
CompositeSchedule scheduleFor(CompositeSchedule s, int ranks);

struct CompositeStats {
  double seconds = 0;             // this rank's wall time in composite()
  uint64_t bytesSent = 0;         // pixel bytes this rank sent (the final gather included)
  uint64_t messages = 0;          // messages this rank sent
  uint64_t pixelsComposited = 0;  // pixels this rank combined
};

// One rank's compositor; it keeps its buffers from frame to frame.
class ImageCompositor {
 public:
  ImageCompositor(MPI_Comm comm, CompositeSchedule schedule);
  ~ImageCompositor();
  ImageCompositor(const ImageCompositor&) = delete;
  ImageCompositor& operator=(const ImageCompositor&) = delete;

  // Composites `part` (this rank's partial image; every rank's has the same size)
  // with the other ranks' in `order` (ranks, front to back), by maximum when
  // `maximum` (MIP). On rank 0, `whole` receives the result (same size; the MIP
  // result still raw, see renderer.h); elsewhere it is left alone.
  void composite(const Image& part, const std::vector<int>& order, bool maximum, Image& whole,
                 CompositeStats& stats);

  struct Scratch;

 private:
  MPI_Comm comm_;
  CompositeSchedule schedule_;
  std::unique_ptr<Scratch> scratch_;
};

}  // namespace octvol::mpi
