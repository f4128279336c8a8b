// NRRD headers: the text up to the blank line, and each field checked and turned into
// the volume's dims, type, byte order, encoding, data file and world (see
// nrrd_source.cpp for what is honoured and what refused).
#include "lib/volume/nrrd_header.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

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
namespace nrrd_detail {

namespace {

constexpr size_t kMaxHeaderBytes = size_t(1) << 20;  // no real header comes near this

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

// ---- Header text ----

// The magic line, the fields (comments and key:=value pairs skipped), and where the
// header ends. Throws InputError when this is not an NRRD header at all.
}  // namespace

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

namespace {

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

}  // namespace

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

std::string dimsText(const glm::u32vec3& d) {
  return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

}  // namespace nrrd_detail

std::optional<std::string> volume_detail::nrrdDataFile(const std::string& path) {
  using namespace nrrd_detail;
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
