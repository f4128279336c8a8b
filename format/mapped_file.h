// A read-only memory mapping of a whole file.
//
// The mapping lives as long as the MappedFile; spans and pointers handed out by
// users of it (OctvFile's tables) are valid only that long. Mapping keeps the
// file's bytes even if the path is later replaced by a rename; a file truncated in
// place is noticed (truncated(), checkIntact()) instead of killing the process.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace octvol::format {

class MappedFile {
 public:
  explicit MappedFile(const std::string& path);  // throws IoError
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  const uint8_t* data() const { return data_; }
  uint64_t size() const { return size_; }
  const std::string& path() const { return path_; }
  // Gives the pages of [offset, offset + bytes) back to the page cache: they leave
  // this process's resident set and are read again (from the cache, or the disk)
  // if touched. Advice only; nothing changes for readers.
  void release(uint64_t offset, uint64_t bytes) const;
  // Whether a read found the file shorter than when it was mapped (another program
  // truncated it): such reads see zeros instead of ending the process by SIGBUS.
  bool truncated() const;
  // Throws FormatError, naming the file and both sizes, if truncated().
  void checkIntact() const;

 private:
  int slot_ = -1;  // in the table the SIGBUS handler reads
  std::string path_;
  const uint8_t* data_ = nullptr;
  uint64_t size_ = 0;
};

}  // namespace octvol::format
