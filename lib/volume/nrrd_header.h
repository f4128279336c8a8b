// The NRRD header: its text read up to the blank line, and its fields turned into what
// the reader needs. Shared by lib/volume/nrrd_header.cpp (parsing) and nrrd_source.cpp
// (the voxels); not for other callers.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "format/error.h"
#include "lib/volume/volume_source.h"

namespace octvol::nrrd_detail {

// A file open for reading; owns its descriptor.
struct InputFile {
  std::string path;
  int fd = -1;
  uint64_t bytes = 0;

  // `role` names the file in messages ("the data file of x.nhdr").
  InputFile(const std::string& p, const std::string& role) : path(p) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
      if (errno == ENOENT && !role.empty())
        throw InputError(role + " " + path + " does not exist; put it where the header says " +
                         "or fix the header's \"data file\" field");
      throw IoError("cannot open " + path + ": " + std::strerror(errno) + "; check the path");
    }
    if (!S_ISREG(st.st_mode))
      throw InputError((role.empty() ? std::string() : role + " ") + path +
                       " is not a regular file; an NRRD header and its data must be files");
    fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0)
      throw IoError("cannot open " + path + ": " + std::strerror(errno) + "; check the path");
    if (::fstat(fd, &st) != 0) {
      ::close(fd);
      throw IoError("cannot stat " + path + ": " + std::strerror(errno));
    }
    bytes = uint64_t(st.st_size);
  }
  ~InputFile() { ::close(fd); }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  // At most `n` bytes from `offset`; fewer only at the end of the file.
  size_t preadFully(unsigned char* dst, size_t n, uint64_t offset) const {
    return volume_detail::preadUpTo(fd, path, dst, n, offset);
  }
};

struct Field {
  std::string name;  // as spelled, e.g. "space directions"
  std::string value;
  int line = 0;
};

struct HeaderText {
  int version = 0;  // N of "NRRD000N"
  std::vector<Field> fields;
  uint64_t end = 0;        // the byte after the header's blank line (attached data start)
  bool blankLine = false;  // false: the header ran to the end of the file
};

// The magic line, the fields (comments and key:=value pairs skipped), and where the
// header ends. Throws InputError when this is not an NRRD header at all.
HeaderText readHeaderText(const InputFile& file);

enum class Encoding { kRaw, kGzip, kText };

// The header as the reader uses it.
struct NrrdHeader {
  VolumeInfo info;
  ByteOrder order = ByteOrder::kLittle;
  Encoding encoding = Encoding::kRaw;
  std::string dataPath;  // the header's own file when the data are attached
  bool attached = true;
  uint64_t lineSkip = 0;
  int64_t byteSkip = 0;  // -1: the data are the file's last bytes (raw only)
  uint64_t dataBytes = 0;
  bool isFloat = false;  // for text: how to parse a value
  bool isSigned = false;
};

// Every field that changes what the voxels are, checked; throws InputError naming the
// line and the fix. `spacing` (the user's) replaces the header's.
NrrdHeader parseHeader(const std::string& path, const HeaderText& text,
                       const std::optional<glm::dvec3>& spacing);

std::string dimsText(const glm::u32vec3& d);

}  // namespace octvol::nrrd_detail
