// TIFF stacks through OpenImageIO: naming the files, checking the pages, the ImageJ
// and resolution metadata, and reading one page at a time (see tiff_stack.h).
#include "lib/image/tiff_stack.h"

#include <OpenImageIO/imageio.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>

#include "format/error.h"

namespace octvol {

namespace fs = std::filesystem;

size_t tiffSampleBytes(TiffSample s) {
  switch (s) {
    case TiffSample::kUInt8:
      return 1;
    case TiffSample::kUInt16:
    case TiffSample::kInt16:
      return 2;
    case TiffSample::kFloat32:
    case TiffSample::kUInt32:
    case TiffSample::kInt32:
      return 4;
    case TiffSample::kFloat64:
      return 8;
  }
  return 0;
}

const char* tiffSampleName(TiffSample s) {
  switch (s) {
    case TiffSample::kUInt8:
      return "uint8";
    case TiffSample::kUInt16:
      return "uint16";
    case TiffSample::kInt16:
      return "int16";
    case TiffSample::kFloat32:
      return "float32";
    case TiffSample::kUInt32:
      return "uint32";
    case TiffSample::kInt32:
      return "int32";
    case TiffSample::kFloat64:
      return "float64";
  }
  return "unknown";
}

namespace {

// Deflate stays near 1000:1 and LZW below 4096:1; zstd and JPEG can go further on a
// constant page, so the bound is loose. It only catches headers no file could back.
constexpr double kMaxInflation = 65536;
constexpr uint64_t kMaxAxis = uint64_t(1) << 31;  // the format's per-axis limit
constexpr size_t kMaxNamedGaps = 8;               // missing numbers listed in a message

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

bool hasTiffExtension(const fs::path& p) {
  const std::string ext = lower(p.extension().string());
  return ext == ".tif" || ext == ".tiff";
}

// ---- Naming the files ----

// A series pattern split around its one placeholder: prefix, digits, suffix.
struct Pattern {
  fs::path folder;
  std::string prefix, suffix;
  int width = 0;  // zero-padded to at least this many digits (0: no padding)
};

// Parses the file name of `spec`; nullopt when it has no placeholder. Throws
// InputError for a name with two placeholders or a malformed % conversion.
std::optional<Pattern> parsePattern(const std::string& spec) {
  const fs::path path(spec);
  const std::string name = path.filename().string();
  Pattern p;
  p.folder = path.parent_path();
  std::string text;  // the literal text so far
  bool found = false;
  auto placeholder = [&](int width, const std::string& what) {
    if (found)
      throw InputError(spec + ": the series pattern has more than one number placeholder (" + what +
                       " after another); use one %d, %0Nd or run of '#'");
    found = true;
    p.prefix = text;
    p.width = width;
    text.clear();
  };
  for (size_t i = 0; i < name.size();) {
    if (name[i] == '%') {
      if (i + 1 < name.size() && name[i + 1] == '%') {
        text += '%';
        i += 2;
        continue;
      }
      size_t j = i + 1;
      const bool zero = j < name.size() && name[j] == '0';
      if (zero) ++j;
      int width = 0;
      while (j < name.size() && std::isdigit(static_cast<unsigned char>(name[j])) && width < 100)
        width = width * 10 + (name[j++] - '0');
      if (j >= name.size() || name[j] != 'd' || width > 9)
        throw InputError(spec + ": \"" + name.substr(i, j + 1 - i) +
                         "\" is not a series placeholder; use %d, %Nd or %0Nd (N up to 9), "
                         "a run of '#', or %% for a literal '%'");
      placeholder(zero ? width : 0, name.substr(i, j + 1 - i));
      i = j + 1;
    } else if (name[i] == '#') {
      size_t j = i;
      while (j < name.size() && name[j] == '#') ++j;
      if (j - i > 9)
        throw InputError(spec + ": a run of " + std::to_string(j - i) +
                         " '#' is more digits than a series number may have (9)");
      placeholder(int(j - i), std::string(j - i, '#'));
      i = j;
    } else {
      text += name[i++];
    }
  }
  if (!found) {
    const std::string folder = p.folder.string();
    if (folder.find('%') != std::string::npos || folder.find('#') != std::string::npos)
      if (!fs::exists(p.folder))
        throw InputError(spec + ": a series placeholder must be in the file name, not in a folder");
    return std::nullopt;
  }
  p.suffix = text;
  return p;
}

// The number `digits` stands for, when the pattern prints exactly `digits` for it.
std::optional<uint64_t> patternNumber(const Pattern& p, const std::string& digits) {
  if (digits.empty() || digits.size() > 18) return std::nullopt;
  uint64_t n = 0;
  for (char c : digits) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return std::nullopt;
    n = n * 10 + uint64_t(c - '0');
  }
  std::string printed = std::to_string(n);
  if (printed.size() < size_t(p.width)) printed.insert(0, size_t(p.width) - printed.size(), '0');
  if (printed != digits) return std::nullopt;
  return n;
}

struct Numbered {
  uint64_t number;
  std::string path;
};

fs::path listedFolder(const fs::path& folder) { return folder.empty() ? fs::path(".") : folder; }

// Regular files (following links) in `folder`, unsorted. Throws IoError.
std::vector<fs::path> filesIn(const fs::path& folder, const std::string& spec) {
  std::vector<fs::path> out;
  std::error_code ec;
  fs::directory_iterator it(listedFolder(folder), ec), end;
  if (ec)
    throw IoError("cannot list " + listedFolder(folder).string() + " for " + spec + ": " +
                  ec.message() + "; check the path");
  for (; it != end; it.increment(ec)) {
    if (ec) throw IoError("cannot list " + folder.string() + ": " + ec.message());
    std::error_code typeEc;
    if (it->is_regular_file(typeEc))
      out.push_back(folder.empty() ? it->path().filename() : it->path());
  }
  return out;
}

// Sorts by number and refuses duplicates and gaps, naming them.
void checkRun(std::vector<Numbered>& files, const std::string& spec) {
  std::sort(files.begin(), files.end(),
            [](const Numbered& a, const Numbered& b) { return a.number < b.number; });
  std::vector<uint64_t> missing;
  uint64_t missingCount = 0;
  for (size_t i = 1; i < files.size(); ++i) {
    if (files[i].number == files[i - 1].number)
      throw InputError(spec + ": " + files[i - 1].path + " and " + files[i].path +
                       " have the same number (" + std::to_string(files[i].number) +
                       "); remove or renumber one of them");
    for (uint64_t n = files[i - 1].number + 1; n < files[i].number; ++n) {
      ++missingCount;
      if (missing.size() < kMaxNamedGaps) missing.push_back(n);
      if (missingCount > kMaxNamedGaps) {
        missingCount += files[i].number - n - 1;
        break;
      }
    }
  }
  if (missingCount == 0) return;
  std::string list;
  for (uint64_t n : missing) list += (list.empty() ? "" : ", ") + std::to_string(n);
  if (missingCount > missing.size()) list += ", ...";
  throw InputError(spec + ": the series runs from " + std::to_string(files.front().number) +
                   " to " + std::to_string(files.back().number) + " but " +
                   std::to_string(missingCount) + " number" + (missingCount > 1 ? "s are" : " is") +
                   " missing (" + list + "); every slice in between must be there");
}

std::vector<std::string> pathsOf(const std::vector<Numbered>& files) {
  std::vector<std::string> out;
  out.reserve(files.size());
  for (const Numbered& f : files) out.push_back(f.path);
  return out;
}

std::vector<std::string> patternFiles(const Pattern& p, const std::string& spec) {
  std::vector<Numbered> files;
  for (const fs::path& f : filesIn(p.folder, spec)) {
    const std::string name = f.filename().string();
    if (name.size() <= p.prefix.size() + p.suffix.size() || name.rfind(p.prefix, 0) != 0 ||
        name.compare(name.size() - p.suffix.size(), p.suffix.size(), p.suffix) != 0)
      continue;
    const std::string digits =
        name.substr(p.prefix.size(), name.size() - p.prefix.size() - p.suffix.size());
    if (const auto n = patternNumber(p, digits)) files.push_back({*n, f.string()});
  }
  if (files.empty())
    throw InputError("no file matches the series pattern " + spec + " (in " +
                     listedFolder(p.folder).string() +
                     "); check the name, the number of digits (%04d and #### mean 4, "
                     "zero-padded; %d means unpadded) and the folder");
  checkRun(files, spec);
  return pathsOf(files);
}

// A folder's .tif files by the last number in their names.
std::vector<std::string> folderFiles(const std::string& folder) {
  std::vector<Numbered> files;
  std::string firstName, firstPrefix, firstSuffix;
  for (const fs::path& f : filesIn(folder, folder)) {
    if (!hasTiffExtension(f)) continue;
    const std::string name = f.filename().string();
    const std::string stem = f.stem().string();
    const size_t end = stem.find_last_of("0123456789");
    if (end == std::string::npos)
      throw InputError(folder + ": " + name +
                       " has no number in its name, so its place in the stack is unknown; "
                       "move it out of the folder, or name the slices with a pattern such "
                       "as slice_%04d.tif");
    size_t begin = end;
    while (begin > 0 && std::isdigit(static_cast<unsigned char>(stem[begin - 1]))) --begin;
    const std::string digits = stem.substr(begin, end + 1 - begin);
    const std::string prefix = stem.substr(0, begin);
    const std::string suffix = stem.substr(end + 1) + lower(f.extension().string());
    if (files.empty()) {
      firstName = name;
      firstPrefix = prefix;
      firstSuffix = suffix;
    } else if (prefix != firstPrefix || suffix != firstSuffix) {
      throw InputError(folder + ": " + firstName + " and " + name +
                       " are named differently around their numbers, so they are not one "
                       "series; move the strays out, or give a pattern such as " +
                       (fs::path(folder) / (firstPrefix + "%d" + firstSuffix)).string());
    }
    if (digits.size() > 18)
      throw InputError(folder + ": the number in " + name + " has more than 18 digits");
    files.push_back({std::stoull(digits), f.string()});
  }
  if (files.empty())
    throw InputError(folder +
                     " is a folder with no .tif or .tiff files; give a volume file, "
                     "a folder of numbered TIFF slices, or a pattern such as "
                     "slice_%04d.tif");
  checkRun(files, folder);
  return pathsOf(files);
}

bool isRegularFile(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

bool isFolder(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

// ---- Metadata ----

// ImageJ's ImageDescription: "ImageJ=1.53t\nimages=40\nslices=40\nunit=micron\n...".
std::map<std::string, std::string> imageJFields(const std::string& description) {
  std::map<std::string, std::string> out;
  if (description.rfind("ImageJ=", 0) != 0) return out;
  size_t at = 0;
  while (at < description.size()) {
    size_t end = description.find('\n', at);
    if (end == std::string::npos) end = description.size();
    const std::string line = description.substr(at, end - at);
    if (const size_t eq = line.find('='); eq != std::string::npos)
      out.emplace(line.substr(0, eq), line.substr(eq + 1));
    at = end + 1;
  }
  return out;
}

// Metres per unit for ImageJ's unit names; 0 for "pixel" and anything unknown.
double unitMetres(const std::string& name) {
  const std::string u = lower(name);
  if (u == "micron" || u == "microns" || u == "um" || u == "\xC2\xB5m" || u == "\xB5m" ||
      u == "\\u00b5m" || u == "micrometer" || u == "micrometre")
    return 1e-6;
  if (u == "nm" || u == "nanometer" || u == "nanometre") return 1e-9;
  if (u == "mm" || u == "millimeter" || u == "millimetre") return 1e-3;
  if (u == "cm" || u == "centimeter" || u == "centimetre") return 1e-2;
  if (u == "m" || u == "meter" || u == "metre") return 1;
  if (u == "inch" || u == "in" || u == "inches") return 0.0254;
  return 0;
}

// Parses a whole number field; nullopt when absent, InputError when not a number.
std::optional<long long> intField(const std::map<std::string, std::string>& f, const char* key,
                                  const std::string& where) {
  const auto it = f.find(key);
  if (it == f.end()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(it->second.c_str(), &end, 10);
  if (end == it->second.c_str() || *end != '\0' || errno == ERANGE || v < 0)
    throw InputError(where + ": ImageJ's ImageDescription has " + key + "=" + it->second +
                     ", not a count; the description is damaged");
  return v;
}

// Spacing and unit from the first page's metadata (see tiff_stack.h).
void readSpacing(const OIIO::ImageSpec& spec, const std::map<std::string, std::string>& ij,
                 TiffStackInfo& info) {
  const std::string resUnit = lower(spec.get_string_attribute("ResolutionUnit", "none"));
  const double resMetres = resUnit == "in" || resUnit == "inch" ? 0.0254
                           : resUnit == "cm"                    ? 0.01
                                                                : 0.0;
  const auto ijUnit = ij.find("unit");
  const double ijMetres = ijUnit == ij.end() ? 0.0 : unitMetres(ijUnit->second);
  const double xyMetres = resMetres > 0 ? resMetres : ijMetres;
  const double zMetres = ijMetres;
  const double known = xyMetres > 0 ? xyMetres : zMetres;
  // The reported unit and the factor from each axis' own unit to it.
  double outMetres = 0;
  if (known > 0) {
    if (known < 1e-4) {
      info.unit = TiffUnit::kMicrometre;
      outMetres = 1e-6;
    } else if (known < 1) {
      info.unit = TiffUnit::kMillimetre;
      outMetres = 1e-3;
    } else {
      info.unit = TiffUnit::kMetre;
      outMetres = 1;
    }
  }
  auto converted = [&](double value, double metres) {
    return metres > 0 && outMetres > 0 ? value * metres / outMetres : value;
  };
  // Resolution means something only with a unit: "none" with no ImageJ unit is a
  // bare aspect ratio (often 72 dpi), not a size.
  if (xyMetres > 0) {
    const OIIO::ParamValue* xr = spec.find_attribute("XResolution", OIIO::TypeDesc::FLOAT);
    const OIIO::ParamValue* yr = spec.find_attribute("YResolution", OIIO::TypeDesc::FLOAT);
    if (xr) info.spacing[0] = converted(1.0 / double(xr->get_float()), xyMetres);
    if (yr) info.spacing[1] = converted(1.0 / double(yr->get_float()), xyMetres);
  }
  if (const auto it = ij.find("spacing"); it != ij.end()) {
    char* end = nullptr;
    const double z = std::strtod(it->second.c_str(), &end);
    info.spacing[2] = end == it->second.c_str() ? std::nan("") : converted(z, zMetres);
  }
}

// ---- Pages ----

std::string channelText(const OIIO::ImageSpec& spec) {
  std::string out;
  for (int c = 0; c < spec.nchannels; ++c) {
    const std::string name = c < int(spec.channelnames.size()) ? spec.channelnames[size_t(c)]
                                                               : "channel" + std::to_string(c);
    out += (out.empty() ? "" : ", ") + name;
  }
  return out;
}

// The sample type of a page, refusing what the volume cannot be made of.
TiffSample sampleOf(const OIIO::ImageSpec& spec, const std::string& where) {
  if (spec.nchannels != 1)
    throw InputError(where + " has " + std::to_string(spec.nchannels) + " channels (" +
                     channelText(spec) +
                     "); a volume slice needs one: convert the stack to greyscale (ImageJ: "
                     "Image > Type > 8-bit or 16-bit; oiiotool in.tif --ch R -o out.tif), or "
                     "split the channels and give one");
  if (spec.depth > 1)
    throw InputError(where + " is a volume image (ImageDepth " + std::to_string(spec.depth) +
                     "), which is not supported; save the volume as pages, one per slice");
  if (spec.deep) throw InputError(where + " holds deep data, which is not supported");
  const int bits = spec.get_int_attribute("oiio:BitsPerSample", int(spec.format.size()) * 8);
  TiffSample s;
  switch (spec.format.basetype) {
    case OIIO::TypeDesc::UINT8:
      s = TiffSample::kUInt8;
      break;
    case OIIO::TypeDesc::UINT16:
      s = TiffSample::kUInt16;
      break;
    case OIIO::TypeDesc::INT16:
      s = TiffSample::kInt16;
      break;
    case OIIO::TypeDesc::FLOAT:
      s = TiffSample::kFloat32;
      break;
    case OIIO::TypeDesc::UINT32:
      s = TiffSample::kUInt32;
      break;
    case OIIO::TypeDesc::INT32:
      s = TiffSample::kInt32;
      break;
    case OIIO::TypeDesc::DOUBLE:
      s = TiffSample::kFloat64;
      break;
    default:
      throw InputError(where + " has " + std::string(spec.format.c_str()) +
                       " samples, which are not supported; convert the stack to uint8, "
                       "uint16, int16 or float32");
  }
  // OpenImageIO widens 1-, 12-bit and other depths, rescaling the values; the stored
  // numbers would not survive, so such files are refused.
  if (bits != int(tiffSampleBytes(s)) * 8)
    throw InputError(where + " has " + std::to_string(bits) +
                     "-bit samples, which are not supported; convert the stack to 8 or 16 "
                     "bits per sample");
  return s;
}

// The shape every page must share, from the first page.
struct PageShape {
  int width = 0, height = 0;
  TiffSample sample = TiffSample::kUInt8;
};

std::string shapeText(int width, int height, TiffSample s) {
  return std::to_string(width) + "x" + std::to_string(height) + " " + tiffSampleName(s);
}

// Refuses a page unlike the first, naming both.
void checkSameShape(const PageShape& first, const std::string& firstWhere,
                    const OIIO::ImageSpec& spec, const std::string& where) {
  const TiffSample s = sampleOf(spec, where);
  if (spec.width != first.width || spec.height != first.height || s != first.sample)
    throw InputError(where + " is " + shapeText(spec.width, spec.height, s) + " but " + firstWhere +
                     " is " + shapeText(first.width, first.height, first.sample) +
                     "; every slice of a stack must have the same size and sample type");
}

// An open TIFF file: OpenImageIO's reader, and the file's size for the inflation bound.
struct TiffFile {
  std::unique_ptr<OIIO::ImageInput> in;
  uint64_t bytes = 0;
};

std::string magicText(const unsigned char* m, size_t n) {
  std::string out;
  for (size_t i = 0; i < n; ++i) {
    char hex[4];
    std::snprintf(hex, sizeof hex, "%02x", m[i]);
    out += (i ? " " : "") + std::string(hex);
  }
  return out;
}

// Opens `path` as TIFF and nothing else: the magic is checked first, so that a damaged
// or foreign file never reaches OpenImageIO's other format readers.
TiffFile openTiffFile(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw IoError("cannot open " + path + ": " + std::strerror(errno) + "; check the path");
  if (!S_ISREG(st.st_mode))
    throw InputError(path + " is not a regular file; a TIFF must be a file");
  unsigned char magic[4] = {0, 0, 0, 0};
  {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw IoError("cannot open " + path + ": " + std::strerror(errno));
    f.read(reinterpret_cast<char*>(magic), 4);
    const auto got = size_t(f.gcount());
    const bool tiff = got == 4 && ((magic[0] == 'I' && magic[1] == 'I' &&
                                    (magic[2] == 42 || magic[2] == 43) && magic[3] == 0) ||
                                   (magic[0] == 'M' && magic[1] == 'M' && magic[2] == 0 &&
                                    (magic[3] == 42 || magic[3] == 43)));
    if (!tiff)
      throw InputError(path + " is not a TIFF file (it starts with " +
                       (got ? magicText(magic, got) : std::string("nothing: it is empty")) +
                       ", not II*\\0 or MM\\0*); give a TIFF, or a volume file another reader "
                       "knows (.nii, .h5:/dataset, raw with --dims)");
  }
  TiffFile out;
  out.bytes = uint64_t(st.st_size);
  out.in = OIIO::ImageInput::create("tiff");
  if (!out.in)
    throw IoError("cannot read " + path + ": OpenImageIO has no TIFF reader (" + OIIO::geterror() +
                  ")");
  OIIO::ImageSpec spec;
  if (!out.in->open(path, spec))
    throw InputError(path + " is not a readable TIFF (" + out.in->geterror() +
                     "); the file is damaged or truncated");
  return out;
}

}  // namespace

// ---- Pages, counted ----

// Walks the chain of image file directories (IFDs) without decoding them: classic
// TIFF (2-byte entry counts, 12-byte entries, 4-byte offsets) and BigTIFF (8, 20, 8).
uint32_t tiffPageCount(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw IoError("cannot open " + path + ": " + std::strerror(errno) + "; check the path");
  f.seekg(0, std::ios::end);
  const auto fileBytes = uint64_t(f.tellg());
  auto readAt = [&](uint64_t offset, void* dst, size_t n) {
    if (offset > fileBytes || n > fileBytes - offset) return false;
    f.seekg(std::streamoff(offset));
    f.read(static_cast<char*>(dst), std::streamsize(n));
    return size_t(f.gcount()) == n;
  };
  unsigned char header[16] = {};
  if (!readAt(0, header, 8) ||
      !((header[0] == 'I' && header[1] == 'I') || (header[0] == 'M' && header[1] == 'M')))
    throw InputError(path + " is not a TIFF file: it does not start with II or MM");
  const bool big = header[0] == 'M';
  auto value = [big](const unsigned char* b, size_t n) {
    uint64_t v = 0;
    for (size_t i = 0; i < n; ++i) v |= uint64_t(b[big ? n - 1 - i : i]) << (8 * i);
    return v;
  };
  const uint64_t version = value(header + 2, 2);
  if (version != 42 && version != 43)
    throw InputError(path + " is not a TIFF file: its version is " + std::to_string(version) +
                     ", not 42 (TIFF) or 43 (BigTIFF)");
  const bool bigTiff = version == 43;
  if (bigTiff && !readAt(0, header, 16))
    throw InputError(path + " is truncated: it ends inside its BigTIFF header");
  const size_t countBytes = bigTiff ? 8 : 2, entryBytes = bigTiff ? 20 : 12,
               offsetBytes = bigTiff ? 8 : 4;
  uint64_t offset = bigTiff ? value(header + 8, 8) : value(header + 4, 4);
  std::set<uint64_t> seen;
  uint32_t pages = 0;
  while (offset != 0) {
    const std::string ifd =
        "page " + std::to_string(pages) + "'s directory (at byte " + std::to_string(offset) + ")";
    if (!seen.insert(offset).second)
      throw InputError(path + ": " + ifd +
                       " is one seen before, so the pages loop; the file "
                       "is damaged");
    unsigned char count[8];
    if (!readAt(offset, count, countBytes))
      throw InputError(path + ": " + ifd + " lies past the end of the file (" +
                       std::to_string(fileBytes) + " bytes); the file is truncated");
    const uint64_t entries = value(count, countBytes);
    unsigned char next[8];
    const double nextAt =
        double(offset) + double(countBytes) + double(entries) * double(entryBytes);
    if (entries == 0 || nextAt + double(offsetBytes) > double(fileBytes) ||
        !readAt(uint64_t(nextAt), next, offsetBytes))
      throw InputError(path + ": " + ifd + " claims " + std::to_string(entries) +
                       " entries, which do not fit in the file (" + std::to_string(fileBytes) +
                       " bytes); the file is truncated or damaged");
    if (++pages > kMaxAxis)
      throw InputError(path + " has more than 2^31 pages, beyond the format's limit");
    offset = value(next, offsetBytes);
  }
  if (pages == 0) throw InputError(path + " holds no pages (its first directory offset is 0)");
  return pages;
}

bool isTiffSeriesPattern(const std::string& spec) {
  if (isRegularFile(spec) || isFolder(spec)) return false;
  const std::string name = fs::path(spec).filename().string();
  return name.find('#') != std::string::npos || name.find('%') != std::string::npos;
}

std::vector<std::string> tiffStackFiles(const std::string& spec) {
  try {
    if (isFolder(spec)) return folderFiles(spec);
    if (!isRegularFile(spec))
      if (const auto pattern = parsePattern(spec)) return patternFiles(*pattern, spec);
  } catch (const Error&) {
    // Opening says what is wrong; until then the name itself is all there is.
  }
  return {spec};
}

// ---- The stack ----

struct TiffStack::Impl {
  TiffStackInfo info;
  TiffFile open;  // a multi-page file, held open; unused for a series
  PageShape shape;
  std::string firstWhere;

  std::string where(uint32_t z) const {
    return info.series ? info.files[z] : info.files[0] + " page " + std::to_string(z);
  }

  // Checks the `pages` pages of one file against the first page of the stack, taking
  // that one's shape and metadata when `first`.
  void checkFile(TiffFile& f, const std::string& path, uint32_t pages, bool first) {
    for (uint32_t p = 0; p < pages; ++p) {
      const std::string here = info.series ? path : path + " page " + std::to_string(p);
      if (!f.in->seek_subimage(int(p), 0))
        throw InputError(here + " cannot be read (" + f.in->geterror() + "); the file is damaged");
      const OIIO::ImageSpec& s = f.in->spec();
      if (first && p == 0) {
        shape.sample = sampleOf(s, here);
        shape.width = s.width;
        shape.height = s.height;
        firstWhere = here;
        if (s.width < 1 || s.height < 1 || uint64_t(s.width) > kMaxAxis ||
            uint64_t(s.height) > kMaxAxis)
          throw InputError(here + " is " + std::to_string(s.width) + "x" +
                           std::to_string(s.height) + " pixels; each axis needs 1 to 2^31 pixels");
        const auto ij = imageJFields(s.get_string_attribute("ImageDescription"));
        checkImageJ(ij, path, pages);
        readSpacing(s, ij, info);
      } else {
        checkSameShape(shape, firstWhere, s, here);
      }
    }
    const double pageBytes =
        double(shape.width) * double(shape.height) * double(tiffSampleBytes(shape.sample));
    if (double(pages) * pageBytes > double(f.bytes) * kMaxInflation)
      throw InputError(
          path + " claims " + std::to_string(pages) + " page" + (pages > 1 ? "s" : "") + " of " +
          shapeText(shape.width, shape.height, shape.sample) + ", more than a file of " +
          std::to_string(f.bytes) + " bytes can hold; the file is damaged");
  }

  // An ImageJ hyperstack's pages interleave channels and time; only plain z stacks
  // (and single images) are slices in order.
  void checkImageJ(const std::map<std::string, std::string>& ij, const std::string& path,
                   uint32_t pages) const {
    if (ij.empty()) return;
    const auto channels = intField(ij, "channels", path);
    const auto slices = intField(ij, "slices", path);
    const auto frames = intField(ij, "frames", path);
    if (channels && *channels > 1)
      throw InputError(path + " is an ImageJ hyperstack of " + std::to_string(*channels) +
                       " channels, whose pages interleave them; split the channels (ImageJ: "
                       "Image > Color > Split Channels) and save the one to convert");
    if (frames && *frames > 1)
      throw InputError(path + " is an ImageJ stack of " + std::to_string(*frames) + " time frames" +
                       (slices && *slices > 1 ? " of " + std::to_string(*slices) + " slices" : "") +
                       ", not one z stack; save one time point (ImageJ: Image > Duplicate), or "
                       "if the frames are z slices, swap them in Image > Properties");
    if (info.series) return;
    const auto images = intField(ij, "images", path);
    if (images && *images > 1 && pages == 1)
      throw InputError(path + " is an ImageJ stack of " + std::to_string(*images) +
                       " images stored as one block after the first page (ImageJ's layout "
                       "for stacks over 4 GiB), which TIFF readers cannot see; save it as an "
                       "image sequence (File > Save As > Image Sequence) and give its folder");
    if (images && *images != pages)
      throw InputError(path + ": ImageJ's description says " + std::to_string(*images) +
                       " images but the file holds " + std::to_string(pages) +
                       " pages; the file is incomplete or was edited by another program");
  }
};

std::unique_ptr<TiffStack> TiffStack::open(const std::string& spec) {
  auto impl = std::make_unique<Impl>();
  TiffStackInfo& info = impl->info;
  const std::string name = fs::path(spec).filename().string();
  if (isRegularFile(spec)) {
    info.files = {spec};
    info.description = "TIFF " + name;
  } else if (isFolder(spec)) {
    info.files = folderFiles(spec);
    info.series = true;
    info.description = "TIFF series " + fs::path(spec).lexically_normal().string();
  } else if (const auto pattern = parsePattern(spec)) {
    info.files = patternFiles(*pattern, spec);
    info.series = true;
    info.description = "TIFF series " + name;
  } else {
    openTiffFile(spec);  // says why the file cannot be opened
    throw IoError("cannot open " + spec);
  }
  if (info.files.size() > kMaxAxis)
    throw InputError(spec + ": " + std::to_string(info.files.size()) +
                     " slices, beyond the format's limit of 2^31");

  if (!info.series) {
    impl->open = openTiffFile(spec);
    info.depth = tiffPageCount(spec);
    impl->checkFile(impl->open, spec, info.depth, true);
  } else {
    for (size_t i = 0; i < info.files.size(); ++i) {
      TiffFile f = openTiffFile(info.files[i]);
      if (const uint32_t pages = tiffPageCount(info.files[i]); pages != 1)
        throw InputError(info.files[i] + " holds " + std::to_string(pages) +
                         " pages; each file of a series is one slice (give a multi-page "
                         "file by itself)");
      impl->checkFile(f, info.files[i], 1, i == 0);
    }
    info.depth = uint32_t(info.files.size());
  }
  info.width = uint32_t(impl->shape.width);
  info.height = uint32_t(impl->shape.height);
  info.sample = impl->shape.sample;
  if (info.series)
    info.description += " (" + std::to_string(info.depth) + " files)";
  else if (info.depth > 1)
    info.description += " (" + std::to_string(info.depth) + " pages)";
  return std::unique_ptr<TiffStack>(new TiffStack(std::move(impl)));
}

TiffStack::TiffStack(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
TiffStack::~TiffStack() = default;

const TiffStackInfo& TiffStack::info() const { return impl_->info; }

void TiffStack::readSlice(uint32_t z, void* dst) {
  Impl& m = *impl_;
  OCTVOL_CHECK(z < m.info.depth);
  TiffFile series;
  TiffFile& f = m.info.series ? (series = openTiffFile(m.info.files[z])) : m.open;
  const int subimage = m.info.series ? 0 : int(z);
  const std::string where = m.where(z);
  if (!f.in->seek_subimage(subimage, 0))
    throw InputError(where + " cannot be read (" + f.in->geterror() +
                     "); was the file changed since it was opened?");
  // The file may have been replaced since open() checked it.
  const OIIO::ImageSpec& s = f.in->spec();
  checkSameShape(m.shape, m.firstWhere, s, where);
  const OIIO::TypeDesc type = s.format;
  // OpenImageIO 2.4 can return true from a read that libtiff cut short (a truncated
  // strip), leaving only the message: both count.
  const bool ok = f.in->read_image(subimage, 0, 0, 1, type, dst);
  if (!ok || f.in->has_error())
    throw InputError(where + " cannot be decoded (" + f.in->geterror() +
                     "); the file is truncated or damaged");
}

}  // namespace octvol
