// The files one run reads and writes, declared together before any work starts.
//
// Every tool declares its inputs and each output it will write (the main output,
// turntable frames, --stats-json, samples) here first; each output is then written
// through AtomicOutput with overwrite = force(). So one rule holds for every file any
// tool writes: an existing file is replaced only with --force; no output is one of
// the run's inputs or another of its outputs, whatever the names say (links, "./",
// hard links); "-" (standard output) is refused rather than written as a file named
// "-"; and every write is atomic.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace octvol::format {

class RunFiles {
 public:
  explicit RunFiles(bool force) : force_(force) {}

  // A file the run reads, as the user named it (missing files are the reader's to
  // report; they are remembered by name).
  void addInput(const std::string& path, const std::string& what);
  // A file the run will write, named by `flag` ("-o", "--stats-json"). Throws
  // UsageError for "-" and for a path that names an input or an earlier output;
  // IoError as AtomicOutput's constructor would (an existing file without force, a
  // device, FIFO, socket or folder, a dangling link, a missing or read-only folder,
  // a name longer than the file system allows).
  void addOutput(const std::string& path, const std::string& flag);

  bool force() const { return force_; }

 private:
  struct Entry {
    std::string path;       // as given
    std::string canonical;  // absolute, links and dots resolved as far as they exist
    std::string label;      // "the input volume", "-o", ...
    bool exists = false;
    dev_t device = 0;
    ino_t inode = 0;
  };
  static Entry entryOf(const std::string& path, const std::string& label);
  static bool sameFile(const Entry& a, const Entry& b);

  bool force_;
  std::vector<Entry> inputs_, outputs_;
};

}  // namespace octvol::format
