// An append-only scratch file of fixed-size records, for data that grows with the
// volume (octbuild's block lists and node runs): written while the volume streams
// through, read back at the end, so that memory stays bounded whatever the input.
//
// The file has no name: it is opened with O_TMPFILE in the given folder (or, where
// the file system refuses that, created with mkstemp and unlinked at once), so it
// never appears in the folder and disappears with its descriptor, even when the
// process is killed. Its space is the folder's file system's, not memory.
//
// Ownership: a Spool owns its descriptor and its append buffer; moving one moves both
// (a moved-from Spool holds nothing). A Cursor reads through the Spool it was made
// from, which must outlive it and not be moved meanwhile.
//
// Threads: append() and flush() from one thread at a time. read() and cursors only
// read (pread, and the append buffer in memory), so several threads may read at once
// while nobody appends.
//
// Errors: IoError naming the folder and `what` (cannot create, write or read back);
// after a failed append() or flush() the spool is lost and should be destroyed.
// Reading past count() is a bug: OCTVOL_CHECK.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace octvol::format {

class Spool {
 public:
  // An empty spool of `recordBytes`-byte records in `folder`; `what` says in messages
  // what it holds ("the block lists"). Throws IoError.
  Spool(const std::string& folder, size_t recordBytes, const std::string& what);
  ~Spool();
  Spool(const Spool&) = delete;
  Spool& operator=(const Spool&) = delete;
  Spool(Spool&& o) noexcept;
  Spool& operator=(Spool&& o) noexcept;

  // Adds `count` records after the last. Buffered (256 KiB); a large append is
  // written directly. Throws IoError (a full disk, a file-size limit, a failing disk).
  void append(const void* records, uint64_t count);
  // Writes the buffered records to the file now (reads do not need it; it only makes a
  // full disk show here rather than at the next append).
  void flush();
  // Copies records [first, first + count) into `out`, buffered ones included.
  void read(uint64_t first, uint64_t count, void* out) const;

  uint64_t count() const { return count_; }
  size_t recordBytes() const { return recordBytes_; }
  uint64_t bytes() const { return count_ * recordBytes_; }  // in the file and buffered

  // Reads records [first, first + count) of a spool in order, `bufferRecords` at a time
  // (a k-way merge over many runs of one spool gives each run a cursor with a small
  // buffer). Holds one buffer; the records come from the spool as it is when they are
  // read.
  class Cursor {
   public:
    Cursor(const Spool& spool, uint64_t first, uint64_t count, size_t bufferRecords);
    // The next record, or nullptr once all `count` have been returned. Valid until the
    // next call of next() on this cursor (or its destruction); other cursors leave it be.
    const void* next();
    uint64_t remaining() const { return end_ - position_ + (filled_ - at_); }

   private:
    const Spool* spool_;
    uint64_t position_;  // the first record not yet in the buffer
    uint64_t end_;
    size_t bufferRecords_;
    std::vector<uint8_t> buffer_;
    size_t at_ = 0, filled_ = 0;  // records: returned, and held, from the buffer
  };

 private:
  void writeAt(const uint8_t* data, size_t bytes);
  [[noreturn]] void fail(const char* doing, int err) const;

  std::string folder_;
  std::string what_;
  size_t recordBytes_ = 0;
  int fd_ = -1;
  uint64_t count_ = 0;           // records appended, buffered ones included
  uint64_t fileBytes_ = 0;       // bytes written to the file
  std::vector<uint8_t> buffer_;  // appended bytes not yet in the file
};

}  // namespace octvol::format
