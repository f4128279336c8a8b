#include "format/atomic_output.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string_view>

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

// Parses all of `s` as a decimal number (a pid or counter in a temporary's name).
bool parseNumber(std::string_view s, long long& value) {
  if (s.empty() || s.size() > 18) return false;
  value = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    value = value * 10 + (c - '0');
  }
  return true;
}

// The longest file name Linux file systems take (NAME_MAX), and the most a temporary's
// name adds to the stem: "-<pid>-<counter>", two 10-digit numbers.
constexpr size_t kMaxNameBytes = 255;
constexpr size_t kSuffixBytes = 22;

// ".<filename>.tmp-", the start of every temporary of `filename`. A name so long that
// the temporary's would pass NAME_MAX keeps its first bytes and gains a hash of the
// whole, so two long names that start alike still get temporaries of their own.
std::string temporaryStem(const std::string& filename) {
  if (1 + filename.size() + 5 + kSuffixBytes <= kMaxNameBytes) return "." + filename + ".tmp-";
  uint64_t hash = 14695981039346656037ull;  // FNV-1a
  for (unsigned char c : filename) hash = (hash ^ c) * 1099511628211ull;
  char hex[17];
  std::snprintf(hex, sizeof(hex), "%016llx", static_cast<unsigned long long>(hash));
  size_t keep = kMaxNameBytes - kSuffixBytes - std::strlen(".~.tmp-") - 16;
  // Cut between characters, not inside a UTF-8 sequence.
  while (keep > 0 && (static_cast<unsigned char>(filename[keep]) & 0xC0) == 0x80) --keep;
  std::string shortened = ".";
  shortened.append(filename, 0, keep);
  shortened.append("~").append(hex).append(".tmp-");
  return shortened;
}

// Removes the temporaries "<stem><pid>-<n>" of `filename` in `dir` whose process no
// longer exists: SIGKILL or a power cut leaves them, and nothing else would ever remove
// them. A pid that exists (or that we may not signal) may still be writing: it stays.
std::vector<std::string> removeStaleTemporaries(const std::filesystem::path& dir,
                                                const std::string& filename) {
  std::vector<std::string> removed;
  const std::string prefix = temporaryStem(filename);
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string_view rest = std::string_view(name).substr(prefix.size());
    const size_t dash = rest.find('-');
    long long pid = 0, n = 0;
    if (dash == std::string_view::npos || !parseNumber(rest.substr(0, dash), pid) ||
        !parseNumber(rest.substr(dash + 1), n) || pid <= 0 || pid > INT32_MAX || pid == ::getpid())
      continue;
    if (::kill(pid_t(pid), 0) == 0 || errno != ESRCH) continue;
    if (::unlink(e.path().c_str()) == 0) removed.push_back(e.path().string());
  }
  return removed;
}

const char* nonRegularKind(std::filesystem::file_type t) {
  switch (t) {
    case std::filesystem::file_type::character:
      return "a character device";
    case std::filesystem::file_type::block:
      return "a block device";
    case std::filesystem::file_type::fifo:
      return "a FIFO";
    case std::filesystem::file_type::socket:
      return "a socket";
    default:
      return "a special file";
  }
}

// rename() that fails with EEXIST instead of replacing an existing target: Linux's
// RENAME_NOREPLACE, or where the file system lacks it, link() and unlink().
bool renameNoReplace(const std::string& from, const std::string& to) {
  if (::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE) == 0) return true;
  if (errno != EINVAL && errno != ENOSYS) return false;
  if (::link(from.c_str(), to.c_str()) != 0) return false;
  ::unlink(from.c_str());
  return true;
}

}  // namespace

AtomicOutput::Target AtomicOutput::checkTarget(const std::string& target, bool overwrite) {
  namespace fs = std::filesystem;
  Target result;
  fs::path t(target);
  if (t.filename().empty()) throw IoError("output path " + target + " names a folder, not a file");
  if (t.filename().string().size() > kMaxNameBytes)
    throw IoError("output name " + t.filename().string().substr(0, 40) + "... is " +
                  std::to_string(t.filename().string().size()) +
                  " bytes long; file systems allow at most 255: choose a shorter name");
  std::error_code ec;
  if (fs::is_symlink(fs::symlink_status(t, ec))) {
    // Written through: the file the link names is replaced, and the link stays.
    const fs::path resolved = fs::canonical(t, ec);
    if (ec)
      throw IoError("output " + target +
                    " is a symbolic link to a file that does not exist; remove the link or "
                    "name the file itself");
    t = resolved;
  }
  result.path = t.string();
  auto status = fs::status(t, ec);
  if (fs::exists(status)) {
    if (fs::is_directory(status)) throw IoError("output path " + target + " is a folder");
    if (!fs::is_regular_file(status))
      throw IoError("output " + target + " is " + nonRegularKind(status.type()) +
                    ", not a regular file: it is never replaced, --force or not; name a file");
    if (!overwrite) throw IoError("output " + target + " exists; pass --force to replace it");
    struct stat st {};
    if (::stat(t.c_str(), &st) == 0) result.replacedMode = int(st.st_mode & 07777);
  }
  fs::path dir = t.has_parent_path() ? t.parent_path() : fs::path(".");
  if (!fs::is_directory(dir, ec))
    throw IoError("cannot write " + target + ": " +
                  (fs::exists(dir, ec) ? dir.string() + " is not a folder"
                                       : "folder " + dir.string() + " does not exist"));
  if (::access(dir.c_str(), W_OK) != 0)
    throw IoError("cannot write " + target + ": folder " + dir.string() + " is not writable");
  return result;
}

AtomicOutput::AtomicOutput(const std::string& target, bool overwrite) : overwrite_(overwrite) {
  namespace fs = std::filesystem;
  const Target checked = checkTarget(target, overwrite);
  target_ = checked.path;
  replacedMode_ = checked.replacedMode;
  const fs::path t(target_);
  const fs::path dir = t.has_parent_path() ? t.parent_path() : fs::path(".");
  stale_ = removeStaleTemporaries(dir, t.filename().string());
  const std::string name = temporaryStem(t.filename().string()) + std::to_string(::getpid()) + "-" +
                           std::to_string(gCounter++);
  temp_ = (dir / name).string();
  slot_ = claimSlot(temp_);
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) ::unlink(temp_.c_str());
  releaseSlot(slot_);
}

void AtomicOutput::commit() {
  if (replacedMode_ >= 0 && ::chmod(temp_.c_str(), mode_t(replacedMode_)) != 0)
    throw IoError("cannot give " + temp_ + " the permissions of " + target_ + ": " +
                  std::strerror(errno));
  fsyncPath(temp_, O_RDONLY, "temporary file");
  if (overwrite_ ? ::rename(temp_.c_str(), target_.c_str()) != 0
                 : !renameNoReplace(temp_, target_)) {
    if (errno == EEXIST)
      throw IoError("output " + target_ +
                    " appeared while this run was writing it (another run?); it was left as it "
                    "is: pass --force to replace it");
    throw IoError("cannot move " + temp_ + " to " + target_ + ": " + std::strerror(errno));
  }
  committed_ = true;
  releaseSlot(slot_);
  slot_ = -1;
  std::filesystem::path t(target_);
  fsyncPath(t.has_parent_path() ? t.parent_path().string() : ".", O_RDONLY | O_DIRECTORY, "folder");
}

void removeAllPendingOutputs() {
  for (int i = 0; i < kMaxPending; ++i)
    if (gPendingUsed[i].load()) ::unlink(gPendingPath[i]);
}

}  // namespace octvol::format
