// Atomic replacement of an output file: write beside the target, then rename.
//
// The temporary is named ".<target>.tmp-<pid>-<n>" in the target's folder, so the
// rename never crosses a file system (a target name so long that this would pass the
// 255-byte limit keeps its first 210 bytes and a hash of the whole). commit() fsyncs the temporary,
// renames it over the target and fsyncs the folder; until then the target is untouched. The
// destructor removes an uncommitted temporary, and removeAllPendingOutputs() (safe
// in a signal handler) removes every temporary still pending in this process, so
// an interrupted run leaves neither a partial target nor a stray temporary.
// SIGKILL runs no handler, so its temporary stays: the next AtomicOutput for the
// same target removes every such temporary whose process (the pid in its name) no
// longer exists, and lists them in staleRemoved() for the tool to report.
#pragma once

#include <string>
#include <vector>

namespace octvol::format {

// Targets that are not regular files are never replaced: a device, FIFO, socket or
// folder at the path is refused, --force or not. A symbolic link is written through
// (its target is replaced, the link keeps pointing at it); a link to nothing is
// refused. A replaced file keeps its permission bits. Without overwrite, commit()
// refuses to replace a file that appeared at the target meanwhile (another run).
class AtomicOutput {
 public:
  // Throws IoError if the target exists and !overwrite, is not a regular file, is a
  // dangling link, or its folder is not writable.
  AtomicOutput(const std::string& target, bool overwrite);
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  // The constructor's checks of `target`, alone: creates and removes nothing. Returns
  // the file that would be written (a link's target) and the permission bits of the
  // file it would replace (-1: none).
  struct Target {
    std::string path;
    int replacedMode = -1;
  };
  static Target checkTarget(const std::string& target, bool overwrite);

  const std::string& tempPath() const { return temp_; }
  const std::string& target() const { return target_; }  // a link's target, resolved
  // Temporaries of this target left by dead processes, removed by the constructor.
  const std::vector<std::string>& staleRemoved() const { return stale_; }
  // fsync, rename over the target, fsync the folder. Throws IoError.
  void commit();

 private:
  std::string target_;
  std::string temp_;
  std::vector<std::string> stale_;
  bool overwrite_ = false;
  int replacedMode_ = -1;  // permission bits of the file replaced, or -1
  int slot_ = -1;          // index in the process-wide pending table
  bool committed_ = false;
};

// Unlinks every pending temporary; async-signal-safe.
void removeAllPendingOutputs();

}  // namespace octvol::format
