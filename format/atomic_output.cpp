#include "format/atomic_output.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "format/error.h"

namespace octvol::format {

namespace {

// Pending temporaries, kept in fixed storage so a signal handler can walk them.
constexpr int kMaxPending = 16;
constexpr size_t kMaxPath = 4096;
char gPendingPath[kMaxPending][kMaxPath];
std::atomic<bool> gPendingUsed[kMaxPending];
std::atomic<unsigned> gCounter{0};

int claimSlot(const std::string& path) {
  if (path.size() + 1 > kMaxPath) return -1;
  for (int i = 0; i < kMaxPending; ++i) {
    bool expected = false;
    if (gPendingUsed[i].load() == false &&
        gPendingUsed[i].compare_exchange_strong(expected, true)) {
      std::memcpy(gPendingPath[i], path.c_str(), path.size() + 1);
      return i;
    }
  }
  return -1;
}

void releaseSlot(int slot) {
  if (slot >= 0) gPendingUsed[slot].store(false);
}

void fsyncPath(const std::string& path, int flags, const std::string& what) {
  int fd = ::open(path.c_str(), flags | O_CLOEXEC);
  if (fd < 0) throw IoError("cannot open " + what + " " + path + ": " + std::strerror(errno));
  if (::fsync(fd) != 0) {
    int e = errno;
    ::close(fd);
    throw IoError("cannot flush " + what + " " + path + ": " + std::strerror(e));
  }
  ::close(fd);
}

}  // namespace

AtomicOutput::AtomicOutput(const std::string& target, bool overwrite) : target_(target) {
  namespace fs = std::filesystem;
  fs::path t(target);
  if (t.filename().empty()) throw IoError("output path " + target + " names a folder, not a file");
  std::error_code ec;
  auto status = fs::status(t, ec);
  if (fs::exists(status)) {
    if (fs::is_directory(status)) throw IoError("output path " + target + " is a folder");
    if (!overwrite)
      throw IoError("output " + target + " exists; pass --force to replace it");
  }
  fs::path dir = t.has_parent_path() ? t.parent_path() : fs::path(".");
  if (!fs::is_directory(dir, ec))
    throw IoError("cannot write " + target + ": folder " + dir.string() + " does not exist");
  if (::access(dir.c_str(), W_OK) != 0)
    throw IoError("cannot write " + target + ": folder " + dir.string() + " is not writable");
  std::string name = ".";
  name += t.filename().string();
  name += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(gCounter++);
  temp_ = (dir / name).string();
  slot_ = claimSlot(temp_);
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) ::unlink(temp_.c_str());
  releaseSlot(slot_);
}

void AtomicOutput::commit() {
  fsyncPath(temp_, O_RDONLY, "temporary file");
  if (::rename(temp_.c_str(), target_.c_str()) != 0)
    throw IoError("cannot move " + temp_ + " to " + target_ + ": " + std::strerror(errno));
  committed_ = true;
  releaseSlot(slot_);
  slot_ = -1;
  std::filesystem::path t(target_);
  fsyncPath(t.has_parent_path() ? t.parent_path().string() : ".", O_RDONLY | O_DIRECTORY,
            "folder");
}

void removeAllPendingOutputs() {
  for (int i = 0; i < kMaxPending; ++i)
    if (gPendingUsed[i].load()) ::unlink(gPendingPath[i]);
}

}  // namespace octvol::format
