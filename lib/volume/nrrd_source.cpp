// NRRD (Teem's "nearly raw raster data"), read without Teem: a text header, then the
// voxels in the same file (.nrrd) or in a file the header names (.nhdr + "data file").
//
// The header is read once, up to its blank line (or the end of a detached header),
// and every field that changes what the voxels mean is either honoured or refused
// with a message; fields that only describe (content, labels, min/max...) are
// skipped. Raw voxels read like a raw file with a header (the shared pread() reader);
// gzip-compressed ones are one inflate stream read forward from the data's offset,
// and text ("ascii") ones one token stream, so slabs that arrive in increasing z cost
// one pass and a step back starts again from the top. Nothing the size of the volume
// is allocated here: sizes that the data cannot hold are refused before reading.
//
// World: "space directions" (one vector per axis, the columns of index -> world) and
// "space origin" (the first voxel's centre) give VolumeInfo::affine, converted to RAS
// from the anatomical space named by "space"; each axis's spacing is its direction's
// length. Spaces without an anatomical meaning (scanner-xyz, 3D-right-handed, or a
// bare "space dimension") give the spacing but no affine, since the affine is RAS by
// definition. Without directions, "spacings" gives the spacing.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>
#include <limits>
#include <map>
#include <optional>
#include <vector>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/volume/volume_source.h"

namespace octvol {

namespace {

constexpr size_t kMaxHeaderBytes = size_t(1) << 20;  // no real header comes near this
// Deflate emits at least one bit per 258-byte match, so no gzip stream inflates to
// more than ~1032 times its size (as in nifti_source.cpp).
constexpr double kMaxInflation = 1040;

std::string numberText(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

std::string dimsText(const glm::u32vec3& d) {
  return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

std::string trimmed(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

std::vector<std::string> words(const std::string& s) {
  std::vector<std::string> out;
  size_t i = 0;
  while (true) {
    i = s.find_first_not_of(" \t", i);
    if (i == std::string::npos) break;
    const size_t end = s.find_first_of(" \t", i);
    out.push_back(s.substr(i, end == std::string::npos ? std::string::npos : end - i));
    if (end == std::string::npos) break;
    i = end;
  }
  return out;
}

// ---- Files ----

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
    size_t got = 0;
    while (got < n) {
      const ssize_t r = ::pread(fd, dst + got, n - got, off_t(offset + got));
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) throw IoError("cannot read " + path + ": " + std::strerror(errno));
      if (r == 0) break;
      got += size_t(r);
    }
    return got;
  }
};

// ---- Header text ----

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
HeaderText readHeaderText(const InputFile& file) {
  std::vector<unsigned char> bytes(size_t(std::min<uint64_t>(file.bytes, kMaxHeaderBytes)));
  bytes.resize(file.preadFully(bytes.data(), bytes.size(), 0));

  HeaderText out;
  size_t at = 0;
  int lineNumber = 0;
  bool complete = false;
  while (at < bytes.size()) {
    const auto* nl =
        static_cast<const unsigned char*>(std::memchr(bytes.data() + at, '\n', bytes.size() - at));
    if (!nl && bytes.size() < file.bytes) break;  // the line runs past what was read
    const size_t lineEnd = nl ? size_t(nl - bytes.data()) : bytes.size();
    std::string line(reinterpret_cast<const char*>(bytes.data() + at), lineEnd - at);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    at = nl ? lineEnd + 1 : lineEnd;
    ++lineNumber;

    if (lineNumber == 1) {
      if (line.size() != 8 || line.compare(0, 7, "NRRD000") != 0 || line[7] < '1' ||
          line[7] > '5') {
        std::string shown;
        for (char c : line.substr(0, 16)) shown += (c >= 0x20 && c < 0x7F) ? c : '?';
        throw InputError(file.path + " is not an NRRD file: it starts with \"" + shown +
                         "\", not a magic line NRRD0001 .. NRRD0005");
      }
      out.version = line[7] - '0';
      continue;
    }
    if (line.empty()) {
      out.blankLine = true;
      complete = true;
      break;
    }
    if (line[0] == '#') continue;
    const size_t colon = line.find(": ");
    const size_t keyValue = line.find(":=");
    if (keyValue != std::string::npos && (colon == std::string::npos || keyValue < colon))
      continue;  // a key:=value pair: free text for other programs
    if (colon == std::string::npos || colon == 0)
      throw InputError(file.path + ", line " + std::to_string(lineNumber) + ": \"" +
                       line.substr(0, 80) +
                       "\" is neither a field (\"name: value\"), a key:=value pair nor a "
                       "comment (#); the header is damaged, or its blank line is missing");
    out.fields.push_back({line.substr(0, colon), trimmed(line.substr(colon + 2)), lineNumber});
  }
  if (lineNumber == 0)
    throw InputError(file.path + (file.bytes == 0
                                      ? " is empty; an NRRD file starts with the line NRRD000N"
                                      : " is not an NRRD file: its first line does not end "
                                        "within " +
                                            std::to_string(kMaxHeaderBytes) + " bytes"));
  if (!complete) {
    if (at < bytes.size() || bytes.size() < file.bytes)
      throw InputError(file.path + ": no blank line ends the header within its first " +
                       std::to_string(kMaxHeaderBytes) +
                       " bytes; the file is damaged or not an NRRD file");
  }
  out.end = at;
  return out;
}

// Fields by their one name (both spellings of those with two, e.g. "datafile").
std::string canonicalName(const std::string& name) {
  static const std::map<std::string, std::string> kAliases = {
      {"datafile", "data file"},
      {"byteskip", "byte skip"},
      {"lineskip", "line skip"},
      {"centerings", "centers"},
      {"axismins", "axis mins"},
      {"axismaxs", "axis maxs"},
      {"oldmin", "old min"},
      {"oldmax", "old max"},
      {"sampleunits", "sample units"},
      {"blocksize", "block size"},
      {"spacedimension", "space dimension"}};
  const auto it = kAliases.find(name);
  return it == kAliases.end() ? name : it->second;
}

// Fields that describe without changing what the voxels are: skipped.
bool isDescriptiveField(const std::string& name) {
  static const char* kNames[] = {"content",      "number",
                                 "min",          "max",
                                 "old min",      "old max",
                                 "centers",      "labels",
                                 "units",        "axis mins",
                                 "axis maxs",    "thicknesses",
                                 "sample units", "measurement frame",
                                 "block size"};
  return std::any_of(std::begin(kNames), std::end(kNames),
                     [&](const char* n) { return name == n; });
}

bool isKnownField(const std::string& name) {
  static const char* kNames[] = {
      "type",         "dimension",   "sizes",    "endian", "encoding",        "data file",
      "byte skip",    "line skip",   "spacings", "space",  "space dimension", "space directions",
      "space origin", "space units", "kinds"};
  return isDescriptiveField(name) || std::any_of(std::begin(kNames), std::end(kNames),
                                                 [&](const char* n) { return name == n; });
}

// ---- Field values ----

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

class FieldReader {
 public:
  FieldReader(const std::string& path, const HeaderText& text) : path_(path) {
    for (const Field& f : text.fields) {
      const std::string name = canonicalName(f.name);
      if (!isKnownField(name))
        throw InputError(path + ", line " + std::to_string(f.line) + ": unknown NRRD field \"" +
                         f.name +
                         "\"; remove it, or write it as a key:=value pair if it is "
                         "information for another program");
      if (!fields_.emplace(name, f).second)
        throw InputError(path + ", line " + std::to_string(f.line) + ": the field \"" + f.name +
                         "\" is given twice; keep one");
    }
  }

  const Field* find(const std::string& name) const {
    const auto it = fields_.find(name);
    return it == fields_.end() ? nullptr : &it->second;
  }
  const Field& require(const std::string& name, const std::string& example) const {
    const Field* f = find(name);
    if (!f)
      throw InputError(path_ + ": the NRRD header has no \"" + name + "\" field, which is " +
                       "required; add one (e.g. \"" + name + ": " + example + "\")");
    return *f;
  }

  [[noreturn]] void fail(const Field& f, const std::string& why) const {
    throw InputError(path_ + ", line " + std::to_string(f.line) + ": \"" + f.name + ": " +
                     f.value.substr(0, 120) + "\": " + why);
  }

  int64_t integer(const Field& f, const std::string& text) const {
    int64_t v = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || end != text.data() + text.size())
      fail(f, "\"" + text + "\" is not a whole number");
    return v;
  }
  // A number, "nan" included (the caller checks what it allows).
  double real(const Field& f, const std::string& text) const {
    double v = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec != std::errc() || end != text.data() + text.size())
      fail(f, "\"" + text + "\" is not a number");
    return v;
  }
  // One word per axis, exactly `count` of them.
  std::vector<std::string> perAxis(const Field& f, size_t count) const {
    std::vector<std::string> w = words(f.value);
    if (w.size() != count)
      fail(f, "has " + std::to_string(w.size()) + " entries, but the dimension is " +
                  std::to_string(count) + "; give one per axis");
    return w;
  }
  // "(a,b,c)" with `n` numbers, or nullopt for "none".
  std::optional<std::vector<double>> vector(const Field& f, const std::string& text,
                                            size_t n) const {
    if (lower(text) == "none") return std::nullopt;
    if (text.size() < 2 || text.front() != '(' || text.back() != ')')
      fail(f, "\"" + text + "\" is not a vector written (x,y,z) or none");
    std::vector<double> out;
    std::string inner = text.substr(1, text.size() - 2);
    size_t start = 0;
    while (true) {
      const size_t comma = inner.find(',', start);
      out.push_back(real(f, trimmed(inner.substr(start, comma - start))));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (out.size() != n)
      fail(f, "the vector \"" + text + "\" has " + std::to_string(out.size()) +
                  " components, but the space has " + std::to_string(n));
    for (double v : out)
      if (!std::isfinite(v)) fail(f, "the vector \"" + text + "\" is not finite");
    return out;
  }
  // Vectors "(..) (..) none ..." as written, with spaces inside the brackets allowed.
  std::vector<std::string> vectorWords(const Field& f) const {
    std::vector<std::string> out;
    const std::string& s = f.value;
    for (size_t i = 0; i < s.size();) {
      if (s[i] == ' ' || s[i] == '\t') {
        ++i;
      } else if (s[i] == '(') {
        const size_t close = s.find(')', i);
        if (close == std::string::npos) fail(f, "a vector's \"(\" has no \")\"");
        std::string v = s.substr(i, close - i + 1);
        v.erase(std::remove_if(v.begin(), v.end(), [](char c) { return c == ' ' || c == '\t'; }),
                v.end());
        out.push_back(v);
        i = close + 1;
      } else {
        const size_t end = s.find_first_of(" \t(", i);
        out.push_back(s.substr(i, end == std::string::npos ? std::string::npos : end - i));
        i = end == std::string::npos ? s.size() : end;
      }
    }
    return out;
  }

 private:
  std::string path_;
  std::map<std::string, Field> fields_;
};

// The voxel type, in every spelling NRRD allows.
void parseType(const FieldReader& r, const Field& f, NrrdHeader& h) {
  const std::string t = lower(f.value);
  auto is = [&](std::initializer_list<const char*> names) {
    return std::any_of(names.begin(), names.end(), [&](const char* n) { return t == n; });
  };
  VolumeInfo& info = h.info;
  if (is({"uchar", "unsigned char", "uint8", "uint8_t"})) {
    info.type = VoxelType::kUInt8;
  } else if (is({"short", "short int", "signed short", "signed short int", "int16", "int16_t"})) {
    info.type = VoxelType::kInt16;
    h.isSigned = true;
  } else if (is({"ushort", "unsigned short", "unsigned short int", "uint16", "uint16_t"})) {
    info.type = VoxelType::kUInt16;
  } else if (is({"int", "signed int", "int32", "int32_t"})) {
    info.wide = WideType::kInt32;
    h.isSigned = true;
  } else if (is({"uint", "unsigned int", "uint32", "uint32_t"})) {
    info.wide = WideType::kUInt32;
  } else if (is({"float"})) {
    info.type = VoxelType::kFloat32;
    h.isFloat = true;
  } else if (is({"double"})) {
    info.wide = WideType::kFloat64;
    h.isFloat = true;
  } else if (is({"char", "signed char", "int8", "int8_t"})) {
    r.fail(f,
           "int8 voxels are not supported (the format stores uint8, uint16, int16 and "
           "float32); convert the volume to int16, e.g. unu convert -t short");
  } else if (is({"longlong", "long long", "long long int", "signed long long",
                 "signed long long int", "int64", "int64_t", "ulonglong", "unsigned long long",
                 "unsigned long long int", "uint64", "uint64_t"})) {
    r.fail(f,
           "64-bit integer voxels are not supported; convert the volume to int32, float or "
           "double, e.g. unu convert -t float");
  } else if (t == "block") {
    r.fail(f, "block voxels (opaque records) are not a scalar volume");
  } else {
    r.fail(f,
           "unknown NRRD type; expected uchar, short, ushort, int, uint, float or double "
           "(or their other spellings: uint8, int16, uint16, int32, uint32...)");
  }
}

// Which 3 of the header's axes are the volume's x, y and z: all of a 3D header's, or
// the three besides a 4D header's single-sample axis (a scalar written with an extra
// axis of size 1, first as Teem puts components, or last as a single time point).
std::vector<size_t> spatialAxes(const FieldReader& r, const Field& dimension,
                                const std::vector<uint64_t>& sizes) {
  const size_t n = sizes.size();
  if (n == 3) return {0, 1, 2};
  if (n != 4)
    r.fail(dimension,
           "octvol reads 3D scalar volumes: dimension 3, or 4 with one axis of "
           "size 1; extract a 3D volume first (unu slice)");
  // The extra axis is the one the header marks as not in space, else the first or
  // last of size 1.
  std::optional<size_t> extra;
  if (const Field* d = r.find("space directions")) {
    const std::vector<std::string> w = r.vectorWords(*d);
    for (size_t a = 0; a < w.size() && a < n; ++a)
      if (lower(w[a]) == "none" && !extra) extra = a;
  }
  if (!extra)
    if (const Field* k = r.find("kinds")) {
      const std::vector<std::string> w = words(k->value);
      for (size_t a = 0; a < w.size() && a < n; ++a) {
        const std::string kind = lower(w[a]);
        if (kind != "domain" && kind != "space" && kind != "time" && kind != "???" &&
            kind != "none" && !extra)
          extra = a;
      }
    }
  if (!extra) extra = sizes[0] == 1 ? 0 : 3;
  if (sizes[*extra] != 1)
    r.fail(dimension, "a 4D volume whose non-spatial axis " + std::to_string(*extra) + " has " +
                          std::to_string(sizes[*extra]) +
                          " samples; octvol reads scalar volumes only: extract one, e.g. unu "
                          "slice -a " +
                          std::to_string(*extra) + " -p 0");
  std::vector<size_t> out;
  for (size_t a = 0; a < n; ++a)
    if (a != *extra) out.push_back(a);
  return out;
}

// Kinds on the volume's axes must be spatial ones; a component axis (RGB-color,
// vector...) means the voxels are not scalars.
void checkKinds(const FieldReader& r, const Field& f, size_t dimension,
                const std::vector<size_t>& axes, const std::vector<uint64_t>& sizes) {
  const std::vector<std::string> w = r.perAxis(f, dimension);
  for (size_t a = 0; a < dimension; ++a) {
    const std::string kind = lower(w[a]);
    const bool spatial = std::find(axes.begin(), axes.end(), a) != axes.end();
    if (!spatial) continue;  // the extra axis has one sample: any kind reads as a scalar
    if (kind == "domain" || kind == "space" || kind == "time" || kind == "???" || kind == "none")
      continue;
    r.fail(f, "axis " + std::to_string(a) + " (" + std::to_string(sizes[a]) +
                  " samples) has kind " + w[a] +
                  ", not a spatial axis; octvol reads scalar volumes only: extract one "
                  "component first, e.g. unu slice -a " +
                  std::to_string(a) + " -p 0");
  }
}

// How one space's axes map to RAS (the sign of world x, y, z), when it has an
// anatomical meaning, and its dimension.
struct SpaceKind {
  int dimension = 0;
  std::optional<glm::dvec3> rasSign;
};

SpaceKind parseSpace(const FieldReader& r, const Field& f) {
  const std::string s = lower(f.value);
  struct Known {
    const char* name;
    const char* abbreviation;
    glm::dvec3 sign;
  };
  static const Known kAnatomical[] = {{"right-anterior-superior", "ras", {1, 1, 1}},
                                      {"left-anterior-superior", "las", {-1, 1, 1}},
                                      {"left-posterior-superior", "lps", {-1, -1, 1}}};
  for (const Known& k : kAnatomical) {
    if (s == k.name || s == k.abbreviation) return {3, k.sign};
    if (s == std::string(k.name) + "-time" || s == std::string(k.abbreviation) + "t")
      return {4, k.sign};
  }
  if (s == "scanner-xyz" || s == "3d-right-handed" || s == "3d-left-handed") return {3, {}};
  if (s == "scanner-xyz-time" || s == "3d-right-handed-time" || s == "3d-left-handed-time")
    return {4, {}};
  r.fail(f,
         "unknown space; expected right-anterior-superior (RAS), left-anterior-superior (LAS), "
         "left-posterior-superior (LPS), their -time forms (RAST, LAST, LPST), scanner-xyz, "
         "3D-right-handed or "
         "3D-left-handed");
}

SpaceUnit unitOf(std::string u) {
  u = lower(u);
  if (u == "mm" || u == "millimeter" || u == "millimeters" || u == "millimetre" ||
      u == "millimetres")
    return SpaceUnit::kMillimetre;
  if (u == "um" || u == "\xc2\xb5m" || u == "micron" || u == "microns" || u == "micrometer" ||
      u == "micrometers" || u == "micrometre" || u == "micrometres")
    return SpaceUnit::kMicrometre;
  if (u == "m" || u == "meter" || u == "meters" || u == "metre" || u == "metres")
    return SpaceUnit::kMetre;
  return SpaceUnit::kUnknown;
}

// "space units": one quoted string per world axis; the volume's unit when the three
// spatial ones agree, kUnknown when one is not a unit we know.
SpaceUnit parseSpaceUnits(const FieldReader& r, const Field& f, int spaceDimension) {
  std::vector<std::string> units;
  const std::string& s = f.value;
  for (size_t i = 0; i < s.size();) {
    if (s[i] == ' ' || s[i] == '\t') {
      ++i;
      continue;
    }
    if (s[i] != '"') r.fail(f, "each unit must be a quoted string, e.g. \"mm\" \"mm\" \"mm\"");
    const size_t close = s.find('"', i + 1);
    if (close == std::string::npos) r.fail(f, "a unit's opening quote has no closing one");
    units.push_back(s.substr(i + 1, close - i - 1));
    i = close + 1;
  }
  if (int(units.size()) != spaceDimension)
    r.fail(f, "has " + std::to_string(units.size()) + " units, but the space has " +
                  std::to_string(spaceDimension) + " axes; give one per axis");
  const SpaceUnit unit = unitOf(units[0]);
  for (int a = 1; a < 3; ++a) {
    const SpaceUnit other = unitOf(units[size_t(a)]);
    if (unit == SpaceUnit::kUnknown || other == SpaceUnit::kUnknown) return SpaceUnit::kUnknown;
    if (other != unit)
      r.fail(f, "the world axes have different units; give one unit for all three");
  }
  return unit;
}

// Spacing and world from space directions/origin or spacings.
void parseGeometry(const FieldReader& r, size_t dimension, const std::vector<size_t>& axes,
                   const std::optional<glm::dvec3>& spacing, NrrdHeader& h) {
  VolumeInfo& info = h.info;
  const Field* spaceField = r.find("space");
  const Field* spaceDimField = r.find("space dimension");
  const Field* directions = r.find("space directions");
  const Field* origin = r.find("space origin");
  const Field* units = r.find("space units");
  const Field* spacings = r.find("spacings");
  if (spaceField && spaceDimField)
    r.fail(*spaceDimField, "a header gives either \"space\" or \"space dimension\", not both");
  SpaceKind space;
  if (spaceField) space = parseSpace(r, *spaceField);
  if (spaceDimField) {
    const int64_t n = r.integer(*spaceDimField, spaceDimField->value);
    if (n < 3 || n > 4)
      r.fail(*spaceDimField, "a 3D volume needs a world of 3 dimensions (or 4 with time)");
    space.dimension = int(n);
  }
  const bool hasSpace = space.dimension > 0;
  for (const Field* f : {directions, origin, units})
    if (f && !hasSpace)
      r.fail(*f,
             "needs a \"space\" (e.g. space: left-posterior-superior) or \"space "
             "dimension\" field before it means anything; add one");
  if (origin && !directions)
    r.fail(*origin,
           "a space origin without space directions places no axis; add \"space "
           "directions\" or remove the origin");

  if (units) info.spaceUnit = parseSpaceUnits(r, *units, space.dimension);

  if (directions) {
    const std::vector<std::string> w = r.vectorWords(*directions);
    if (w.size() != dimension)
      r.fail(*directions, "has " + std::to_string(w.size()) + " entries, but the dimension is " +
                              std::to_string(dimension) + "; give one per axis");
    glm::dmat3 worldFromIndex(0.0);
    for (size_t c = 0; c < 3; ++c) {
      const auto v = r.vector(*directions, w[axes[c]], size_t(space.dimension));
      if (!v)
        r.fail(*directions, "axis " + std::to_string(axes[c]) +
                                " of the volume has no direction (none); every spatial axis "
                                "needs one");
      worldFromIndex[int(c)] = glm::dvec3((*v)[0], (*v)[1], (*v)[2]);
    }
    for (size_t a = 0; a < dimension; ++a)
      if (std::find(axes.begin(), axes.end(), a) == axes.end() && lower(w[a]) != "none")
        r.fail(*directions,
               "the single-sample axis " + std::to_string(a) + " must have the direction none");
    glm::dvec3 lengths;
    for (int c = 0; c < 3; ++c) lengths[c] = glm::length(worldFromIndex[c]);
    // Directions that span no volume (parallel, or zero) cannot place the voxels.
    const double det = glm::determinant(worldFromIndex);
    if (!(std::abs(det) > 1e-9 * lengths.x * lengths.y * lengths.z))
      r.fail(*directions,
             "the directions of the three axes are zero or parallel; the "
             "header is damaged");
    glm::dvec3 originValue(0.0);
    if (origin) {
      const auto o = r.vector(*origin, trimmed(origin->value), size_t(space.dimension));
      if (!o) r.fail(*origin, "the origin must be a vector (x,y,z)");
      originValue = glm::dvec3((*o)[0], (*o)[1], (*o)[2]);
    }
    if (spacing) {
      // The user's spacing replaces each direction's length; the orientation stays.
      for (int c = 0; c < 3; ++c) worldFromIndex[c] *= (*spacing)[c] / lengths[c];
      info.spacing = *spacing;
    } else {
      info.spacing = lengths;
      if (const std::string why = spacingProblem(info.spacing, info.dims); !why.empty())
        r.fail(*directions, "the lengths of the directions cannot be the voxel spacing: " + why +
                                "; pass --spacing X,Y,Z with the real spacing");
    }
    if (spacings) {
      // Teem forbids both on one axis; a header that gives both must at least agree.
      const std::vector<std::string> s = r.perAxis(*spacings, dimension);
      for (size_t c = 0; c < 3; ++c) {
        const double v = r.real(*spacings, s[axes[c]]);
        if (!std::isnan(v) && std::abs(v - lengths[int(c)]) > 1e-6 * lengths[int(c)])
          r.fail(*spacings,
                 "disagrees with the lengths of the space directions; remove it "
                 "(the directions say the spacing)");
      }
    }
    if (space.rasSign) {
      const glm::dvec3 sign = *space.rasSign;  // the anatomical space's axes, flipped to RAS
      glm::dmat4 affine(1.0);
      for (int c = 0; c < 3; ++c) affine[c] = glm::dvec4(sign * worldFromIndex[c], 0.0);
      affine[3] = glm::dvec4(sign * originValue, 1.0);
      info.affine = affine;
      info.affineSource = "NRRD space directions";
    }
    return;
  }

  if (spacing) {
    info.spacing = *spacing;  // the user's, checked by openVolume
  } else if (spacings) {
    const std::vector<std::string> s = r.perAxis(*spacings, dimension);
    for (size_t c = 0; c < 3; ++c) info.spacing[int(c)] = r.real(*spacings, s[axes[c]]);
    if (const std::string why = spacingProblem(info.spacing, info.dims); !why.empty())
      r.fail(*spacings, "cannot be the voxel spacing: " + why +
                            "; pass --spacing X,Y,Z with the real spacing");
  }
}

// The one file a "data file" value names, relative to the header's folder; nullopt
// for the multi-file forms ("LIST", or a printf pattern with min, max and step).
std::optional<std::string> singleDataFile(const std::string& value, const std::string& header) {
  const std::vector<std::string> w = words(value);
  if (w.empty() || w[0] == "LIST" || (w[0].find('%') != std::string::npos && w.size() >= 4))
    return std::nullopt;
  std::filesystem::path data(value);
  if (data.is_relative()) data = std::filesystem::path(header).parent_path() / data;
  return data.string();
}

// Where the voxels are: this file or the one "data file" names. A list of files, or a
// numbered series, is refused.
void parseDataFile(const FieldReader& r, const std::string& path, NrrdHeader& h) {
  const Field* f = r.find("data file");
  if (!f) {
    h.dataPath = path;
    h.attached = true;
    return;
  }
  const std::optional<std::string> data = singleDataFile(f->value, path);
  if (!data) {
    if (words(f->value).empty()) r.fail(*f, "names no file");
    r.fail(*f,
           "the voxels are split over several files, which octvol does not read; join "
           "them into one (e.g. unu join) and name it here");
  }
  h.dataPath = *data;
  h.attached = false;
}

NrrdHeader parseHeader(const std::string& path, const HeaderText& text,
                       const std::optional<glm::dvec3>& spacing) {
  const FieldReader r(path, text);
  NrrdHeader h;
  parseType(r, r.require("type", "ushort"), h);

  const Field& dimensionField = r.require("dimension", "3");
  const int64_t dimension = r.integer(dimensionField, dimensionField.value);
  if (dimension < 1 || dimension > 16)
    r.fail(dimensionField, "an NRRD has 1 to 16 axes; octvol reads 3D volumes");
  const Field& sizesField = r.require("sizes", "256 256 128");
  std::vector<uint64_t> sizes;
  for (const std::string& s : r.perAxis(sizesField, size_t(dimension))) {
    const int64_t v = r.integer(sizesField, s);
    if (v < 1) r.fail(sizesField, "every axis needs at least one sample");
    sizes.push_back(uint64_t(v));
  }
  const std::vector<size_t> axes = spatialAxes(r, dimensionField, sizes);
  for (int c = 0; c < 3; ++c) {
    if (sizes[axes[size_t(c)]] > (uint64_t(1) << 31))
      r.fail(sizesField, "axis " + std::to_string(axes[size_t(c)]) + " has " +
                             std::to_string(sizes[axes[size_t(c)]]) +
                             " samples, beyond the format's limit of 2^31 per axis");
    h.info.dims[c] = uint32_t(sizes[axes[size_t(c)]]);
  }
  validateDims(h.info.dims, h.info.type, path);
  if (__builtin_mul_overflow(h.info.voxelCount(), uint64_t(h.info.sampleBytes()), &h.dataBytes))
    throw InputError(path + ": sizes " + dimsText(h.info.dims) +
                     " come to more than 2^64 bytes; check the sizes");
  if (const Field* k = r.find("kinds")) checkKinds(r, *k, size_t(dimension), axes, sizes);

  const Field& encodingField = r.require("encoding", "raw");
  const std::string encoding = lower(encodingField.value);
  if (encoding == "raw") {
    h.encoding = Encoding::kRaw;
  } else if (encoding == "gzip" || encoding == "gz") {
    h.encoding = Encoding::kGzip;
  } else if (encoding == "txt" || encoding == "text" || encoding == "ascii") {
    h.encoding = Encoding::kText;
  } else if (encoding == "bzip2" || encoding == "bz2") {
    r.fail(encodingField,
           "bzip2-compressed voxels are not read; save the volume raw or gzip-compressed "
           "(unu save -f nrrd -e gzip -i IN -o OUT.nrrd)");
  } else if (encoding == "hex" || encoding == "zrl") {
    r.fail(encodingField,
           "this encoding is not read; save the volume raw or gzip-compressed "
           "(unu save -f nrrd -e gzip -i IN -o OUT.nrrd)");
  } else {
    r.fail(encodingField, "unknown encoding; expected raw, gzip or ascii");
  }

  if (const Field* e = r.find("endian")) {
    const std::string v = lower(e->value);
    if (v == "little")
      h.order = ByteOrder::kLittle;
    else if (v == "big")
      h.order = ByteOrder::kBig;
    else
      r.fail(*e, "expected little or big");
  } else if (h.info.sampleBytes() > 1 && h.encoding != Encoding::kText) {
    throw InputError(path +
                     ": the NRRD header has no \"endian\" field, which multi-byte voxels "
                     "need; add \"endian: little\" (or big, if the data were written so)");
  }

  if (const Field* f = r.find("line skip")) {
    const int64_t v = r.integer(*f, f->value);
    if (v < 0) r.fail(*f, "a line skip is 0 or more lines");
    h.lineSkip = uint64_t(v);
  }
  if (const Field* f = r.find("byte skip")) {
    h.byteSkip = r.integer(*f, f->value);
    if (h.byteSkip < -1) r.fail(*f, "a byte skip is 0 or more bytes, or -1 (the last bytes)");
    if (h.byteSkip == -1 && h.encoding != Encoding::kRaw)
      r.fail(*f, "byte skip -1 (the data end the file) needs raw encoding");
    if (h.byteSkip != 0 && h.encoding == Encoding::kText)
      r.fail(*f, "ascii voxels take a line skip, not a byte skip");
  }
  parseDataFile(r, path, h);
  parseGeometry(r, size_t(dimension), axes, spacing, h);

  h.info.format = "NRRD";
  const std::string name = std::filesystem::path(path).filename().string();
  h.info.description =
      "NRRD " + name +
      (h.attached ? std::string() : " + " + std::filesystem::path(h.dataPath).filename().string());
  return h;
}

// ---- Gzip-compressed voxels ----

// Inflates one file region forward (gzip or zlib, concatenated members included),
// reading it in pieces with pread(); rewind() starts again. Owns no descriptor.
class InflateStream {
 public:
  InflateStream(const InputFile& file, uint64_t begin) : file_(file), begin_(begin) {
    if (inflateInit2(&z_, 15 + 32) != Z_OK)
      throw IoError("cannot start inflating " + file.path + ": out of memory");
    in_.resize(256 * 1024);
    filePos_ = begin_;
  }
  ~InflateStream() { inflateEnd(&z_); }
  InflateStream(const InflateStream&) = delete;
  InflateStream& operator=(const InflateStream&) = delete;

  void rewind() {
    inflateReset(&z_);
    z_.avail_in = 0;
    filePos_ = begin_;
    ended_ = false;
  }

  // Up to `n` inflated bytes; fewer only where the compressed data end (complete or
  // cut off: ended() tells which). Throws InputError on damaged data.
  uint64_t read(unsigned char* dst, uint64_t n) {
    uint64_t done = 0;
    while (done < n) {
      if (z_.avail_in == 0 && !refill()) break;
      if (ended_) {
        // Another gzip member may follow; anything else after the stream is not ours.
        if (z_.next_in[0] != 0x1f) break;
        inflateReset(&z_);
        ended_ = false;
      }
      z_.next_out = dst + done;
      z_.avail_out = uInt(std::min<uint64_t>(n - done, uint64_t(1) << 30));
      const uInt before = z_.avail_out;
      const int ret = inflate(&z_, Z_NO_FLUSH);
      done += before - z_.avail_out;
      if (ret == Z_STREAM_END) {
        ended_ = true;
      } else if (ret != Z_OK && ret != Z_BUF_ERROR) {
        throw InputError(file_.path + " holds damaged gzip data (" +
                         (z_.msg ? z_.msg : "inflate error " + std::to_string(ret)) +
                         ") near byte " + std::to_string(filePos_) +
                         "; the file is corrupt, or its encoding is not gzip");
      }
    }
    return done;
  }
  // The data ended where a stream did, not cut off inside one.
  bool ended() const { return ended_; }

 private:
  bool refill() {
    if (filePos_ >= file_.bytes) return false;
    const size_t got = file_.preadFully(
        in_.data(), size_t(std::min<uint64_t>(in_.size(), file_.bytes - filePos_)), filePos_);
    if (got == 0) return false;
    filePos_ += got;
    z_.next_in = in_.data();
    z_.avail_in = uInt(got);
    return true;
  }

  const InputFile& file_;
  uint64_t begin_;
  uint64_t filePos_;
  z_stream z_{};
  std::vector<unsigned char> in_;
  bool ended_ = false;
};

// Reads values of `bytes` bytes in increasing z from a forward stream; the base of
// the gzip and text sources. `skip` uncompressed bytes (gzip's byte skip) come first.
class StreamSource : public VolumeSource {
 public:
  StreamSource(std::unique_ptr<InputFile> file, NrrdHeader h)
      : file_(std::move(file)), h_(std::move(h)) {}
  const VolumeInfo& info() const override { return h_.info; }

 protected:
  std::unique_ptr<InputFile> file_;
  NrrdHeader h_;
};

class GzSource final : public StreamSource {
 public:
  GzSource(std::unique_ptr<InputFile> file, NrrdHeader h, uint64_t begin)
      : StreamSource(std::move(file), std::move(h)), stream_(*file_, begin) {}

  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    OCTVOL_CHECK(uint64_t(z0) + nz <= h_.info.dims.z);
    const uint64_t slice = h_.info.sliceBytes();
    const uint64_t start = uint64_t(h_.byteSkip) + uint64_t(z0) * slice;
    if (start < position_) {
      stream_.rewind();  // a stream reads forward only: start again and skip
      position_ = 0;
    }
    if (start > position_) {
      scratch_.resize(size_t(std::min<uint64_t>(start - position_, uint64_t(1) << 20)));
      while (position_ < start) {
        const uint64_t want = std::min<uint64_t>(start - position_, scratch_.size());
        const uint64_t got = stream_.read(scratch_.data(), want);
        position_ += got;
        if (got < want) throwTruncated(start);
      }
    }
    const uint64_t bytes = uint64_t(nz) * slice;
    position_ += stream_.read(static_cast<unsigned char*>(dst), bytes);
    if (position_ < start + bytes) throwTruncated(start + bytes);
    if (z0 + nz == h_.info.dims.z && !endChecked_) checkEnd();
    volume_detail::toHostOrder(dst, uint64_t(nz) * h_.info.dims.x * h_.info.dims.y,
                               h_.info.sampleBytes(), h_.order);
  }

 private:
  [[noreturn]] void throwTruncated(uint64_t needed) const {
    const std::string how = stream_.ended() ? "the gzip stream ends" : "the gzip stream is cut off";
    throw InputError(file_->path + " is truncated: the header promises " +
                     std::to_string(h_.dataBytes) + " bytes of voxels (" + dimsText(h_.info.dims) +
                     ") after a byte skip of " + std::to_string(h_.byteSkip) +
                     ", so uncompressed byte " + std::to_string(needed) + " was needed, but " +
                     how + " after " + std::to_string(position_) +
                     " bytes; the file is damaged or incomplete");
  }

  // A slice or more after the voxels means the header's sizes or type are wrong.
  void checkEnd() {
    endChecked_ = true;
    const uint64_t slice = h_.info.sliceBytes();
    scratch_.resize(std::max<size_t>(scratch_.size(), size_t(std::min<uint64_t>(slice, 1 << 20))));
    uint64_t extra = 0;
    while (extra < slice) {
      const uint64_t want = std::min<uint64_t>(slice - extra, scratch_.size());
      const uint64_t got = stream_.read(scratch_.data(), want);
      extra += got;
      if (got < want) break;
    }
    position_ += extra;
    if (extra >= slice)
      throw InputError(file_->path + " holds at least a slice (" + std::to_string(slice) +
                       " bytes) more than the voxels its header describes: the header's sizes "
                       "or type do not match the data; fix them in the header");
  }

  InflateStream stream_;
  uint64_t position_ = 0;  // uncompressed bytes read so far
  bool endChecked_ = false;
  std::vector<unsigned char> scratch_;
};

// ---- Text voxels ----

// The smallest magnitude that rounds to infinity as a float: halfway past FLT_MAX.
constexpr double kFloatOverflow = 0x1.ffffffp127;

// Numbers separated by white space or commas, read forward through a buffer.
class TextSource final : public StreamSource {
 public:
  TextSource(std::unique_ptr<InputFile> file, NrrdHeader h, uint64_t begin)
      : StreamSource(std::move(file), std::move(h)), begin_(begin), filePos_(begin) {
    buffer_.resize(64 * 1024);
  }

  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    OCTVOL_CHECK(uint64_t(z0) + nz <= h_.info.dims.z);
    const uint64_t perSlice = uint64_t(h_.info.dims.x) * h_.info.dims.y;
    const uint64_t first = uint64_t(z0) * perSlice;
    if (first < index_) {
      filePos_ = begin_;
      have_ = used_ = 0;
      index_ = 0;
    }
    std::string token;
    while (index_ < first) {
      if (!nextToken(token)) throwTruncated();
      ++index_;
    }
    auto* out = static_cast<unsigned char*>(dst);
    const size_t bytes = h_.info.sampleBytes();
    for (uint64_t i = 0; i < uint64_t(nz) * perSlice; ++i) {
      if (!nextToken(token)) throwTruncated();
      store(token, out + i * bytes);
      ++index_;
    }
    if (index_ == h_.info.voxelCount() && nextToken(token))
      throw InputError(file_->path + " holds more values than its header's sizes (" +
                       dimsText(h_.info.dims) + ") describe, the first extra being \"" +
                       token.substr(0, 40) +
                       "\": the sizes do not match the data; fix them in the header");
  }

 private:
  [[noreturn]] void throwTruncated() const {
    throw InputError(file_->path + " is truncated: the header promises " +
                     std::to_string(h_.info.voxelCount()) + " values (" + dimsText(h_.info.dims) +
                     "), but the text ends after " + std::to_string(index_) +
                     "; the file is incomplete or its sizes are wrong");
  }

  int nextChar() {
    if (used_ == have_) {
      if (filePos_ >= file_->bytes) return -1;
      have_ = file_->preadFully(buffer_.data(), buffer_.size(), filePos_);
      used_ = 0;
      if (have_ == 0) return -1;
      filePos_ += have_;
    }
    return buffer_[used_++];
  }

  bool nextToken(std::string& token) {
    token.clear();
    int c;
    do {
      c = nextChar();
    } while (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == ',');
    while (c >= 0 && c != ' ' && c != '\t' && c != '\n' && c != '\r' && c != ',') {
      if (token.size() >= 64)
        throw InputError(file_->path + ": value " + std::to_string(index_) +
                         " is longer than any number; the data are not ascii numbers");
      token += char(c);
      c = nextChar();
    }
    return !token.empty();
  }

  // One value, checked to fit the voxel type, in host order.
  void store(const std::string& t, unsigned char* out) const {
    const char* b = t.data();
    const char* e = b + t.size();
    if (b != e && *b == '+') ++b;
    auto bad = [&](const char* what) {
      throw InputError(file_->path + ": value " + std::to_string(index_) + " \"" + t + "\" " +
                       what + "; fix the data or the header's type");
    };
    if (h_.isFloat) {
      double v = 0;
      const auto [end, ec] = std::from_chars(b, e, v);
      if (end != e || ec == std::errc::invalid_argument) bad("is not a number");
      const bool isDouble = h_.info.wide == WideType::kFloat64;
      if (ec == std::errc::result_out_of_range ||
          (!isDouble && std::isfinite(v) && std::abs(v) >= kFloatOverflow))
        bad("is out of the range of the header's type");
      if (isDouble) {
        std::memcpy(out, &v, 8);
      } else {
        const auto f = float(v);
        std::memcpy(out, &f, 4);
      }
      return;
    }
    int64_t v = 0;
    const auto [end, ec] = std::from_chars(b, e, v);
    if (end != e || ec != std::errc()) bad("is not a whole number");
    int64_t lo = 0, hi = 0;
    const size_t bytes = h_.info.sampleBytes();
    if (h_.isSigned) {
      hi = bytes == 2 ? std::numeric_limits<int16_t>::max() : std::numeric_limits<int32_t>::max();
      lo = -hi - 1;
    } else {
      hi = bytes == 1   ? std::numeric_limits<uint8_t>::max()
           : bytes == 2 ? std::numeric_limits<uint16_t>::max()
                        : std::numeric_limits<uint32_t>::max();
    }
    if (v < lo || v > hi) bad("is out of the range of the header's type");
    if (bytes == 1) {
      out[0] = uint8_t(v);
    } else if (bytes == 2) {
      const auto s = uint16_t(v);
      std::memcpy(out, &s, 2);
    } else {
      const auto s = uint32_t(v);
      std::memcpy(out, &s, 4);
    }
  }

  uint64_t begin_;
  uint64_t filePos_;
  uint64_t index_ = 0;  // values read so far
  std::vector<unsigned char> buffer_;
  size_t have_ = 0, used_ = 0;
};

// ---- Opening ----

// The offset after `lines` more lines from `from` in the data file.
uint64_t skipLines(const InputFile& data, uint64_t from, uint64_t lines, const std::string& hdr) {
  std::vector<unsigned char> buf(64 * 1024);
  uint64_t at = from, seen = 0;
  while (seen < lines) {
    const size_t got = data.preadFully(buf.data(), buf.size(), at);
    if (got == 0)
      throw InputError(hdr + ": line skip " + std::to_string(lines) + ", but " + data.path +
                       " ends after " + std::to_string(seen) +
                       " lines of data; fix the header's line skip");
    size_t i = 0;
    for (; i < got && seen < lines; ++i)
      if (buf[i] == '\n') ++seen;
    at += i;
  }
  return at;
}

std::string typeText(const VolumeInfo& info) {
  return info.wide != WideType::kNone ? wideTypeName(info.wide) : format::voxelTypeName(info.type);
}

}  // namespace

std::unique_ptr<VolumeSource> openNrrdVolume(const std::string& path,
                                             const std::optional<glm::dvec3>& spacing) {
  const InputFile header(path, "");
  const HeaderText text = readHeaderText(header);
  NrrdHeader h = parseHeader(path, text, spacing);
  if (h.attached && !text.blankLine)
    throw InputError(path +
                     ": the header names no data file and no blank line ends it, so no voxels "
                     "follow; add \"data file: NAME\" or the missing data");

  auto data =
      std::make_unique<InputFile>(h.dataPath, h.attached ? "" : "the data file of " + path + ",");
  uint64_t begin = h.attached ? text.end : 0;
  if (h.lineSkip > 0) begin = skipLines(*data, begin, h.lineSkip, path);
  const std::string what = std::to_string(h.dataBytes) + " bytes of voxels (" +
                           dimsText(h.info.dims) + " " + typeText(h.info) + ")";

  switch (h.encoding) {
    case Encoding::kRaw: {
      uint64_t offset = 0;
      if (h.byteSkip == -1) {
        if (data->bytes < begin || data->bytes - begin < h.dataBytes)
          throw InputError(data->path + " is truncated: the header promises " + what +
                           " at the end of the file (byte skip -1), but only " +
                           std::to_string(data->bytes > begin ? data->bytes - begin : 0) +
                           " bytes follow the header; the file is incomplete or its sizes "
                           "are wrong");
        offset = data->bytes - h.dataBytes;
      } else {
        offset = begin + uint64_t(h.byteSkip);
        const uint64_t found = data->bytes > offset ? data->bytes - offset : 0;
        if (found < h.dataBytes)
          throw InputError(data->path + " is truncated: the header promises " + what +
                           " from byte " + std::to_string(offset) + ", so expected " +
                           std::to_string(h.dataBytes) + " bytes, found " + std::to_string(found) +
                           "; the file is incomplete or its sizes are " + "wrong");
        // A slice or more beyond the voxels: written with other sizes than it states.
        if (found - h.dataBytes >= h.info.sliceBytes())
          throw InputError(data->path + " holds " + std::to_string(found - h.dataBytes) +
                           " bytes after the " + what + " its header describes from byte " +
                           std::to_string(offset) +
                           ": the header's sizes or type do not match the data; fix them "
                           "(or give byte skip -1 if the voxels end the file)");
      }
      data.reset();  // the pread() reader opens its own
      return volume_detail::openContiguousVolume(h.dataPath, h.info, h.order, offset);
    }
    case Encoding::kGzip: {
      const double most = double(data->bytes - std::min(begin, data->bytes)) * kMaxInflation;
      if (double(h.dataBytes) + double(h.byteSkip) > most)
        throw InputError(data->path + " is truncated: the header promises " + what +
                         " after a byte skip of " + std::to_string(h.byteSkip) + ", but the " +
                         std::to_string(data->bytes - std::min(begin, data->bytes)) +
                         " gzip-compressed bytes from byte " + std::to_string(begin) +
                         " inflate to at most " + numberText(most) +
                         "; the file is incomplete or its sizes are wrong");
      return std::make_unique<GzSource>(std::move(data), std::move(h), begin);
    }
    case Encoding::kText: {
      // Each value takes a character and a separator (the last none).
      const uint64_t bytes = data->bytes - std::min(begin, data->bytes);
      if (h.info.voxelCount() > bytes / 2 + 1)
        throw InputError(data->path + " is truncated: the header promises " +
                         std::to_string(h.info.voxelCount()) + " ascii values (" +
                         dimsText(h.info.dims) + "), which need at least " +
                         std::to_string(2 * h.info.voxelCount() - 1) + " bytes, found " +
                         std::to_string(bytes) + "; the file is incomplete or its sizes are wrong");
      return std::make_unique<TextSource>(std::move(data), std::move(h), begin);
    }
  }
  OCTVOL_CHECK(false);
  return nullptr;
}

std::optional<std::string> volume_detail::nrrdDataFile(const std::string& path) {
  try {
    const InputFile header(path, "");
    const HeaderText text = readHeaderText(header);
    for (const Field& f : text.fields) {
      if (canonicalName(f.name) == "data file") return singleDataFile(f.value, path);
    }
  } catch (const Error&) {
    // openNrrdVolume() says what is wrong with the header.
  }
  return std::nullopt;
}

}  // namespace octvol
