// Colour tables: reading the formats atlases ship, and the generated palette.
//
// The format is decided by content (full description in TRANSFER_FUNCTIONS.md):
//   - binary bytes, exactly 768 of them        MRIcron/ImageJ .lut (256 r, 256 g, 256 b)
//   - text, by the first line that is no comment:
//       "* ..."  or  S INDEX R G B             MRIcron text .lut
//       IDX R G B A VIS MSH "LABEL"            ITK-SNAP label descriptions
//       INDEX R G B NAME..., R G B in [0, 1]   FSLeyes .lut
//       INDEX NAME R G B [A [TISSUE]]          FreeSurfer; 3D Slicer after "# Color table file"
//   and every later line must have that format's shape.
//
// Every violation is a UsageError "FILE:LINE: what is wrong (expected ...)"; what the
// operating system refuses is an IoError.
#define GLM_ENABLE_EXPERIMENTAL
#include "lib/shade/color_table.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <glm/gtx/color_space.hpp>
#include <glm/vec3.hpp>
#include <map>
#include <optional>
#include <string_view>

#include "format/error.h"

namespace octvol {

namespace {

constexpr size_t kMricronEntries = 256;
constexpr size_t kMricronBinaryBytes = 3 * kMricronEntries;
constexpr const char* kChannelNames[3] = {"red", "green", "blue"};
constexpr std::string_view kSlicerTableHeader = "Color table file";
constexpr std::string_view kSlicerProceduralHeader = "Color procedural file";
constexpr const char* kExpectedFormats =
    "'INDEX NAME R G B [A]' (FreeSurfer, 3D Slicer), 'IDX R G B A VIS MSH \"LABEL\"' (ITK-SNAP), "
    "'INDEX R G B NAME' with colours in [0, 1] (FSLeyes), 'S INDEX R G B' or 768 bytes "
    "(MRIcron .lut)";

std::string where(const std::string& fileName, int line) {
  return fileName + ":" + std::to_string(line) + ": ";
}

// --- Text: lines and tokens ---------------------------------------------------

struct Token {
  std::string_view text;
  bool quoted = false;
};

struct TextLine {
  int number = 0;
  std::vector<Token> tokens;  // empty for blank and comment lines
  std::string_view comment;   // a whole-line comment without its '#', trimmed
};

constexpr std::string_view kBlanks = " \t\r\f\v";

std::string_view trimmed(std::string_view s) {
  size_t first = s.find_first_not_of(kBlanks);
  if (first == std::string_view::npos) return {};
  return s.substr(first, s.find_last_not_of(kBlanks) - first + 1);
}

// Splits on blanks; "..." is one token (ITK-SNAP's names hold spaces); a token that
// starts with '#' begins a comment running to the end of the line.
std::vector<Token> tokensOf(std::string_view line, const std::string& fileName, int number) {
  std::vector<Token> tokens;
  size_t pos = 0;
  while (true) {
    pos = line.find_first_not_of(kBlanks, pos);
    if (pos == std::string_view::npos || line[pos] == '#') break;
    if (line[pos] == '"') {
      size_t close = line.find('"', pos + 1);
      if (close == std::string_view::npos) {
        throw UsageError(where(fileName, number) +
                         "a quoted name has no closing quote (expected \"NAME\")");
      }
      tokens.push_back({line.substr(pos + 1, close - pos - 1), true});
      pos = close + 1;
      continue;
    }
    size_t end = line.find_first_of(kBlanks, pos);
    if (end == std::string_view::npos) end = line.size();
    tokens.push_back({line.substr(pos, end - pos), false});
    pos = end;
  }
  return tokens;
}

std::vector<TextLine> linesOf(std::string_view text, const std::string& fileName) {
  constexpr std::string_view kBom = "\xEF\xBB\xBF";
  if (text.substr(0, kBom.size()) == kBom) text.remove_prefix(kBom.size());
  std::vector<TextLine> lines;
  int number = 0;
  while (!text.empty()) {
    size_t end = text.find('\n');
    std::string_view line = text.substr(0, end);
    text.remove_prefix(end == std::string_view::npos ? text.size() : end + 1);
    ++number;
    TextLine parsed;
    parsed.number = number;
    std::string_view body = trimmed(line);
    if (!body.empty() && body.front() == '#') {
      parsed.comment = trimmed(body.substr(1));
    } else {
      parsed.tokens = tokensOf(line, fileName, number);
    }
    lines.push_back(std::move(parsed));
  }
  return lines;
}

// No bytes a text editor would not write: NUL and the other control characters but
// blanks. Bytes from 0x80 are allowed, for UTF-8 names.
bool looksLikeText(std::string_view bytes) {
  for (unsigned char c : bytes) {
    if ((c < 0x20 && std::string_view(" \t\r\n\f\v").find(char(c)) == std::string_view::npos) ||
        c == 0x7F) {
      return false;
    }
  }
  return true;
}

// --- Numbers ------------------------------------------------------------------

bool parseInteger(std::string_view token, int64_t& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, value);
  return !token.empty() && ec == std::errc() && ptr == end;
}

bool parseNumber(std::string_view token, double& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, value);
  return !token.empty() && ec == std::errc() && ptr == end && std::isfinite(value);
}

bool isInteger(const Token& t) {
  int64_t v;
  return !t.quoted && parseInteger(t.text, v);
}

bool isNumber(const Token& t) {
  double v;
  return !t.quoted && parseNumber(t.text, v);
}

// Reads one field of a row; each throws with the line, the field and what it expects.
class RowReader {
 public:
  RowReader(const std::string& fileName, const TextLine& line, const char* shape)
      : at_(where(fileName, line.number)), line_(line), shape_(shape) {}

  const std::string& at() const { return at_; }

  [[noreturn]] void fail(const std::string& problem) const {
    throw UsageError(at_ + problem + " (expected " + shape_ + ")");
  }

  // Between lo and hi fields; hi = npos for no upper bound.
  void expectFieldCount(size_t lo, size_t hi) const {
    size_t n = line_.tokens.size();
    if (n >= lo && n <= hi) return;
    std::string range = lo == hi ? std::to_string(lo)
                        : hi == std::string_view::npos
                            ? std::to_string(lo) + " or more"
                            : std::to_string(lo) + " to " + std::to_string(hi);
    fail("the row has " + std::to_string(n) + " field(s) where this table's rows have " + range);
  }

  int64_t labelId(size_t field) const {
    int64_t id;
    const Token& t = line_.tokens[field];
    if (t.quoted || !parseInteger(t.text, id)) {
      fail("label id '" + std::string(t.text) + "' is not an integer");
    }
    if (id < 0) fail("label id " + std::to_string(id) + " is negative; ids are 0 or above");
    return id;
  }

  // An integer in [lo, hi], named `what` in messages.
  int64_t integerIn(size_t field, int64_t lo, int64_t hi, const std::string& what) const {
    int64_t v;
    const Token& t = line_.tokens[field];
    if (t.quoted || !parseInteger(t.text, v)) {
      fail(what + " '" + std::string(t.text) + "' is not an integer");
    }
    if (v < lo || v > hi) {
      fail(what + " " + std::to_string(v) + " is outside " + std::to_string(lo) + ".." +
           std::to_string(hi));
    }
    return v;
  }

  uint8_t channel255(size_t field, int channel) const {
    return uint8_t(integerIn(field, 0, 255, kChannelNames[channel]));
  }

  // A number in [0, 1], as a byte.
  uint8_t unitAsByte(size_t field, const std::string& what) const {
    double v;
    const Token& t = line_.tokens[field];
    if (t.quoted || !parseNumber(t.text, v)) {
      fail(what + " '" + std::string(t.text) + "' is not a number");
    }
    if (!(v >= 0.0 && v <= 1.0)) fail(what + " " + std::string(t.text) + " is outside [0, 1]");
    return uint8_t(std::lround(v * 255.0));
  }

 private:
  std::string at_;
  const TextLine& line_;
  std::string shape_;
};

// Fields [first, last) (to the end by default) joined by single spaces: a name
// written unquoted, or a line quoted in a message.
std::string joinedFrom(const std::vector<Token>& tokens, size_t first,
                       size_t last = std::string_view::npos) {
  std::string s;
  for (size_t i = first; i < std::min(last, tokens.size()); ++i) {
    if (!s.empty()) s += ' ';
    s += tokens[i].text;
  }
  return s;
}

// --- Text formats -------------------------------------------------------------

// The format a table's first row has; nullopt when it matches none.
std::optional<ColorTableFormat> formatOfRow(const TextLine& row, bool slicerHeader) {
  const std::vector<Token>& t = row.tokens;
  if (!t[0].quoted && t[0].text.front() == '*') return ColorTableFormat::kMricronText;
  if (t[0].text == "S" && t.size() == 5) return ColorTableFormat::kMricronText;
  if (!isInteger(t[0])) return std::nullopt;
  if (t.size() == 8 && t[7].quoted) return ColorTableFormat::kItkSnap;
  if (t.size() >= 4 && isNumber(t[1]) && isNumber(t[2]) && isNumber(t[3])) {
    return ColorTableFormat::kFsleyes;
  }
  // By the name's place, so that a bad colour is reported as one.
  if (t.size() >= 5 && t.size() <= 7 && !isNumber(t[1])) {
    return slicerHeader ? ColorTableFormat::kSlicer : ColorTableFormat::kFreeSurfer;
  }
  return std::nullopt;
}

const char* rowShape(ColorTableFormat format) {
  switch (format) {
    case ColorTableFormat::kFreeSurfer:
      return "'INDEX NAME R G B [TRANSPARENCY [TISSUE]]' with integers 0..255, as in FreeSurfer's "
             "colour tables";
    case ColorTableFormat::kSlicer:
      return "'INDEX NAME R G B [OPACITY]' with integers 0..255, as in 3D Slicer's colour tables";
    case ColorTableFormat::kItkSnap:
      return "'IDX R G B A VIS MSH \"LABEL\"' with R G B 0..255, A in [0, 1], VIS and MSH 0 or "
             "1, as in ITK-SNAP's label descriptions";
    case ColorTableFormat::kFsleyes:
      return "'INDEX R G B NAME' with R G B in [0, 1], as in FSLeyes' .lut files";
    case ColorTableFormat::kMricronText:
      return "'S INDEX R G B' with INDEX 0..255 and colours 0..255, after a '*' header, as in "
             "MRIcron's text .lut files";
    default:
      return "a colour-table row";
  }
}

// One row as an entry; `format` is the table's. Null for MRIcron's '*' header lines.
std::optional<LabelColor> entryOfRow(const TextLine& row, ColorTableFormat format,
                                     const std::string& fileName, bool& sawTransparency) {
  const std::vector<Token>& t = row.tokens;
  RowReader read(fileName, row, rowShape(format));
  LabelColor c;
  switch (format) {
    case ColorTableFormat::kFreeSurfer:
    case ColorTableFormat::kSlicer: {
      read.expectFieldCount(5, format == ColorTableFormat::kFreeSurfer ? 7 : 6);
      c.id = read.labelId(0);
      if (t[1].quoted) read.fail("the name is quoted");
      c.name = std::string(t[1].text);
      c.r = read.channel255(2, 0);
      c.g = read.channel255(3, 1);
      c.b = read.channel255(4, 2);
      c.a = 255;
      if (t.size() >= 6) {
        // FreeSurfer stores transparency (alpha = 255 - t, CTABreadASCII); Slicer opacity.
        if (format == ColorTableFormat::kFreeSurfer) {
          c.a = uint8_t(255 - read.integerIn(5, 0, 255, "transparency"));
          sawTransparency = true;
        } else {
          c.a = uint8_t(read.integerIn(5, 0, 255, "opacity"));
        }
      }
      if (t.size() == 7) read.integerIn(6, INT32_MIN, INT32_MAX, "tissue type");  // checked, unused
      return c;
    }
    case ColorTableFormat::kItkSnap: {
      read.expectFieldCount(8, 8);
      if (!t[7].quoted) read.fail("the label is not quoted");
      c.id = read.labelId(0);
      c.r = read.channel255(1, 0);
      c.g = read.channel255(2, 1);
      c.b = read.channel255(3, 2);
      // ITK-SNAP's header calls A "transparency", but writes 1 for its visible labels and
      // 0 for "Clear Label": it is opacity. A hidden label (VIS 0) draws nothing.
      c.a = read.unitAsByte(4, "alpha");
      if (read.integerIn(5, 0, 1, "visibility") == 0) c.a = 0;
      read.integerIn(6, 0, 1, "mesh visibility");
      c.name = std::string(t[7].text);
      return c;
    }
    case ColorTableFormat::kFsleyes: {
      read.expectFieldCount(4, std::string_view::npos);
      c.id = read.labelId(0);
      uint8_t* channels[3] = {&c.r, &c.g, &c.b};
      for (size_t ch = 0; ch < 3; ++ch) {
        // "1 255 0 0 name": 0..255 colours with the name last, which FSLeyes does not write.
        double v;
        if (parseNumber(t[ch + 1].text, v) && v > 1.0) {
          read.fail(std::string(kChannelNames[ch]) + " " + std::string(t[ch + 1].text) +
                    " is above 1; a table of 0..255 colours gives the name second, "
                    "'INDEX NAME R G B'");
        }
        *channels[ch] = read.unitAsByte(ch + 1, kChannelNames[ch]);
      }
      c.a = 255;
      c.name = joinedFrom(t, 4);
      return c;
    }
    case ColorTableFormat::kMricronText: {
      if (!t[0].quoted && t[0].text.front() == '*') return std::nullopt;  // the column header
      if (t[0].text != "S") read.fail("the row does not start with 'S'");
      read.expectFieldCount(5, 5);
      c.id = read.integerIn(1, 0, kMricronEntries - 1, "index");
      c.r = read.channel255(2, 0);
      c.g = read.channel255(3, 1);
      c.b = read.channel255(4, 2);
      c.a = 255;
      return c;
    }
    default:
      OCTVOL_CHECK(false);
      return std::nullopt;
  }
}

// "INDEX NAME [CODE]" rows and nothing else: MRIcron's .nii.txt, names without colours.
bool looksLikeNameList(const TextLine& row) {
  const std::vector<Token>& t = row.tokens;
  return isInteger(t[0]) && t.size() >= 2 && t.size() <= 3 && !isNumber(t[1]) &&
         (t.size() == 2 || isInteger(t[2]));
}

ColorTable parseText(const std::vector<TextLine>& lines, const std::string& fileName) {
  bool slicerHeader = false;
  std::optional<ColorTableFormat> format;
  bool sawTransparency = false;
  std::vector<LabelColor> entries;
  std::map<int64_t, int> lineOfId;
  int lastLine = 1;

  for (const TextLine& line : lines) {
    lastLine = line.number;
    if (line.tokens.empty()) {
      // 3D Slicer marks its tables (opacity, not FreeSurfer's transparency) with a header.
      if (!format && line.comment.substr(0, kSlicerTableHeader.size()) == kSlicerTableHeader) {
        slicerHeader = true;
      }
      if (!format &&
          line.comment.substr(0, kSlicerProceduralHeader.size()) == kSlicerProceduralHeader) {
        throw UsageError(where(fileName, line.number) +
                         "a 3D Slicer procedural colour map gives colours for a value range, "
                         "not labels (expected a colour table for label ids: " +
                         kExpectedFormats + ")");
      }
      continue;
    }
    if (!format) {
      format = formatOfRow(line, slicerHeader);
      if (!format && looksLikeNameList(line)) {
        throw UsageError(where(fileName, line.number) +
                         "'INDEX NAME [CODE]' rows give label names but no colours, as in "
                         "MRIcron's .nii.txt (load the .lut beside it, which holds the colours, "
                         "or give a table: " +
                         kExpectedFormats + ")");
      }
      if (!format) {
        throw UsageError(where(fileName, line.number) + "'" + joinedFrom(line.tokens, 0) +
                         "' is no colour-table row we read (expected " + kExpectedFormats + ")");
      }
    }
    std::optional<LabelColor> entry = entryOfRow(line, *format, fileName, sawTransparency);
    if (!entry) continue;
    auto [it, inserted] = lineOfId.emplace(entry->id, line.number);
    if (!inserted) {
      throw UsageError(where(fileName, line.number) + "label " + std::to_string(entry->id) +
                       " is listed again (first on line " + std::to_string(it->second) +
                       "; expected each label once)");
    }
    entries.push_back(std::move(*entry));
  }

  // MRIcron's text form is the binary .lut written out: entry 0 is the background.
  if (format == ColorTableFormat::kMricronText) {
    entries.erase(std::remove_if(entries.begin(), entries.end(),
                                 [](const LabelColor& c) { return c.id == 0; }),
                  entries.end());
  }
  if (entries.empty()) {
    throw UsageError(where(fileName, lastLine) + "the table lists no labels (expected rows of " +
                     (format ? rowShape(*format) : kExpectedFormats) + ")");
  }
  // Under FreeSurfer's reading (transparency) a table with opacity in that column would
  // show nothing; 3D Slicer's header says which one a file means.
  if (format == ColorTableFormat::kFreeSurfer && sawTransparency &&
      std::all_of(entries.begin(), entries.end(),
                  [](const LabelColor& c) { return c.id == 0 || c.a == 0; })) {
    throw UsageError(fileName +
                     ": every label is fully transparent: the value after R G B is FreeSurfer's "
                     "transparency (0 = opaque) unless the file says otherwise (if it is "
                     "opacity, 255 = opaque, as 3D Slicer writes, start the file with the line "
                     "'# Color table file')");
  }
  return ColorTable(std::move(entries), *format);
}

// --- MRIcron .lut -------------------------------------------------------------

ColorTable parseMricronBinary(std::string_view bytes) {
  // The background, entry 0, is left out; names files may bring it back.
  std::vector<LabelColor> entries;
  for (size_t i = 1; i < kMricronEntries; ++i) {
    LabelColor c;
    c.id = int64_t(i);
    c.r = uint8_t(bytes[i]);
    c.g = uint8_t(bytes[kMricronEntries + i]);
    c.b = uint8_t(bytes[2 * kMricronEntries + i]);
    c.a = 255;
    entries.push_back(c);
  }
  return ColorTable(std::move(entries), ColorTableFormat::kMricronBinary);
}

// The names file beside an MRIcron .lut: "x.nii.lut" -> "x.nii.txt" (".TXT" for ".LUT").
std::optional<std::string> namesFileOf(const std::string& path) {
  if (path.size() < 4) return std::nullopt;
  std::string ext = path.substr(path.size() - 4);
  if (ext == ".lut") return path.substr(0, path.size() - 4) + ".txt";
  if (ext == ".LUT") return path.substr(0, path.size() - 4) + ".TXT";
  return std::nullopt;
}

// --- Files --------------------------------------------------------------------

// The whole of a small regular file. `what` names it in messages ("colour table").
std::string readSmallFile(const std::string& path, const char* what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    throw IoError("cannot open " + std::string(what) + " " + path + ": " + std::strerror(errno) +
                  " (check the path)");
  }
  auto refuseKind = [&](const struct stat& s) {
    if (S_ISDIR(s.st_mode)) {
      throw IoError(path + ": is a folder, not a " + what + " (give the table's file)");
    }
    if (!S_ISREG(s.st_mode)) {
      throw IoError(path + ": is not a regular file (a FIFO, socket or device; expected a " + what +
                    " file)");
    }
  };
  refuseKind(st);
  auto refuseSize = [&](uint64_t size) {
    if (size > ColorTable::kMaxFileBytes) {
      throw UsageError(path + ": " + std::to_string(size) + " bytes is too large for a " + what +
                       " (expected at most " + std::to_string(ColorTable::kMaxFileBytes >> 20) +
                       " MiB; real tables are a few hundred KiB)");
    }
  };
  refuseSize(uint64_t(st.st_size));

  // O_NONBLOCK: a FIFO put in place of the file after the check above does not hang.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    throw IoError("cannot open " + std::string(what) + " " + path + ": " + std::strerror(errno));
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  if (::fstat(fd, &st) != 0) {
    throw IoError("cannot stat " + std::string(what) + " " + path + ": " + std::strerror(errno));
  }
  refuseKind(st);
  refuseSize(uint64_t(st.st_size));

  // Read to the end, not to st_size, but never past the limit: the file may grow.
  std::string bytes;
  bytes.resize(size_t(st.st_size) + 1);
  size_t got = 0;
  while (true) {
    if (got == bytes.size()) {
      if (bytes.size() > ColorTable::kMaxFileBytes) refuseSize(bytes.size());
      bytes.resize(std::min<size_t>(bytes.size() * 2, ColorTable::kMaxFileBytes + 1));
    }
    const ssize_t r = ::read(fd, bytes.data() + got, bytes.size() - got);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) {
      throw IoError("cannot read " + std::string(what) + " " + path + ": " + std::strerror(errno));
    }
    if (r == 0) break;
    got += size_t(r);
  }
  bytes.resize(got);
  refuseSize(got);
  return bytes;
}

// Applies MRIcron's names file to `table` (an MRIcron .lut): only the ids it lists stay,
// named as it says. Lines are "INDEX NAME [CODE]"; a name may hold spaces.
ColorTable withNames(const ColorTable& table, const std::string& lutPath,
                     const std::string& namesPath) {
  const std::string text = readSmallFile(namesPath, "label-name file");
  if (!looksLikeText(text)) {
    throw UsageError(namesPath + ": is not text (expected the label names of " + lutPath +
                     " as 'INDEX NAME' lines, as MRIcron's .nii.txt files hold)");
  }
  const char* shape = "'INDEX NAME [CODE]' with INDEX 0..255, the names of an MRIcron .lut";
  std::vector<LabelColor> entries;
  std::map<int64_t, int> lineOfId;
  int lastLine = 1;
  for (const TextLine& line : linesOf(text, namesPath)) {
    lastLine = line.number;
    if (line.tokens.empty()) continue;
    RowReader read(namesPath, line, shape);
    if (line.tokens.size() < 2) read.fail("the line has no name");
    const int64_t id = read.integerIn(0, 0, kMricronEntries - 1, "index");
    auto [it, inserted] = lineOfId.emplace(id, line.number);
    if (!inserted) {
      read.fail("label " + std::to_string(id) + " is listed again (first on line " +
                std::to_string(it->second) + ")");
    }
    LabelColor c;
    if (id == 0) {
      c.id = 0;  // the background: the table gives it no colour, the constructor none either
    } else if (const LabelColor* found = table.find(id)) {
      c = *found;
    } else {
      read.fail("label " + std::to_string(id) + " has no colour in " + lutPath);
    }
    // AAL's files add a numeric code after the name: not part of it.
    size_t nameEnd = line.tokens.size();
    if (nameEnd >= 3 && isInteger(line.tokens.back())) --nameEnd;
    c.name = joinedFrom(line.tokens, 1, nameEnd);
    entries.push_back(std::move(c));
  }
  if (entries.empty()) {
    throw UsageError(where(namesPath, lastLine) + "the names file lists no labels (expected " +
                     shape + ")");
  }
  return ColorTable(std::move(entries), table.format());
}

}  // namespace

const char* colorTableFormatName(ColorTableFormat format) {
  switch (format) {
    case ColorTableFormat::kGenerated:
      return "generated palette";
    case ColorTableFormat::kFreeSurfer:
      return "FreeSurfer colour table";
    case ColorTableFormat::kSlicer:
      return "3D Slicer colour table";
    case ColorTableFormat::kItkSnap:
      return "ITK-SNAP label descriptions";
    case ColorTableFormat::kFsleyes:
      return "FSLeyes lookup table";
    case ColorTableFormat::kMricronBinary:
      return "MRIcron binary .lut";
    case ColorTableFormat::kMricronText:
      return "MRIcron text .lut";
  }
  return "colour table";
}

// --- Construction ---------------------------------------------------------------

ColorTable::ColorTable(std::vector<LabelColor> entries, ColorTableFormat format)
    : entries_(std::move(entries)), format_(format) {
  if (entries_.empty()) throw UsageError("colour table has no entries (expected at least one)");
  std::stable_sort(entries_.begin(), entries_.end(),
                   [](const LabelColor& x, const LabelColor& y) { return x.id < y.id; });
  for (size_t i = 0; i < entries_.size(); ++i) {
    if (entries_[i].id < 0) {
      throw UsageError("colour table: label id " + std::to_string(entries_[i].id) +
                       " is negative (expected ids 0 or above)");
    }
    if (i > 0 && entries_[i].id == entries_[i - 1].id) {
      throw UsageError("colour table: label " + std::to_string(entries_[i].id) +
                       " is listed twice (expected each label once)");
    }
  }
  if (entries_.front().id == 0) entries_.front().a = 0;
}

ColorTable ColorTable::parse(const std::string& bytes, const std::string& fileName) {
  if (bytes.size() > kMaxFileBytes) {
    throw UsageError(fileName + ": " + std::to_string(bytes.size()) +
                     " bytes is too large for a colour table (expected at most " +
                     std::to_string(kMaxFileBytes >> 20) + " MiB)");
  }
  if (bytes.empty()) {
    throw UsageError(fileName + ": is empty (expected a colour table: " + kExpectedFormats + ")");
  }
  if (!looksLikeText(bytes)) {
    if (bytes.size() == kMricronBinaryBytes) return parseMricronBinary(bytes);
    throw UsageError(fileName + ": " + std::to_string(bytes.size()) +
                     " bytes of binary data are no colour table we read (expected exactly " +
                     std::to_string(kMricronBinaryBytes) +
                     " bytes, an MRIcron/ImageJ .lut, or a text table: " + kExpectedFormats + ")");
  }
  std::vector<TextLine> lines = linesOf(bytes, fileName);
  // 768 printable bytes may still be a binary .lut (a map without dark entries): text
  // only if its first row is one of ours.
  if (bytes.size() == kMricronBinaryBytes) {
    auto firstRow = std::find_if(lines.begin(), lines.end(),
                                 [](const TextLine& l) { return !l.tokens.empty(); });
    if (firstRow == lines.end() || !formatOfRow(*firstRow, false)) {
      return parseMricronBinary(bytes);
    }
  }
  return parseText(lines, fileName);
}

ColorTable ColorTable::load(const std::string& path) {
  ColorTable table = parse(readSmallFile(path, "colour table"), path);
  if (table.format() != ColorTableFormat::kMricronBinary &&
      table.format() != ColorTableFormat::kMricronText) {
    return table;
  }
  std::optional<std::string> namesPath = namesFileOf(path);
  struct stat st {};
  if (!namesPath || ::stat(namesPath->c_str(), &st) != 0) return table;
  return withNames(table, path, *namesPath);
}

// --- The generated palette --------------------------------------------------------

LabelColor ColorTable::generatedColor(int64_t id) {
  if (id < 0) {
    throw UsageError("generated colour for label " + std::to_string(id) +
                     " (expected ids 0 or above)");
  }
  LabelColor c;
  c.id = id;
  if (id == 0) return c;  // the background: transparent black
  // Consecutive labels are a golden-ratio turn (137.5 degrees) apart in hue, which
  // keeps any run of labels spread around the wheel; saturation and value cycle with
  // coprime periods 3 and 5 so that labels whose hues come close again (8, 13, 21...
  // apart) still differ in the other two.
  constexpr double kGoldenTurn = 0.6180339887498949;
  constexpr double kSaturations[3] = {0.85, 0.60, 0.75};
  constexpr double kValues[5] = {0.95, 0.80, 0.88, 0.70, 0.62};
  const double turn = std::fmod(double(id) * kGoldenTurn, 1.0);
  const glm::dvec3 rgb =
      glm::rgbColor(glm::dvec3(turn * 360.0, kSaturations[id % 3], kValues[id % 5]));
  c.r = uint8_t(std::lround(std::clamp(rgb.r, 0.0, 1.0) * 255.0));
  c.g = uint8_t(std::lround(std::clamp(rgb.g, 0.0, 1.0) * 255.0));
  c.b = uint8_t(std::lround(std::clamp(rgb.b, 0.0, 1.0) * 255.0));
  c.a = 255;
  return c;
}

ColorTable ColorTable::generated(int64_t maxLabel) {
  if (maxLabel < 0 || maxLabel > kMaxGeneratedLabel) {
    throw UsageError("generated colour table up to label " + std::to_string(maxLabel) +
                     " (expected a largest label from 0 to " + std::to_string(kMaxGeneratedLabel) +
                     "; give a colour table for label maps with larger ids)");
  }
  std::vector<LabelColor> entries;
  entries.reserve(size_t(maxLabel) + 1);
  for (int64_t id = 0; id <= maxLabel; ++id) entries.push_back(generatedColor(id));
  return ColorTable(std::move(entries), ColorTableFormat::kGenerated);
}

// --- Lookup -----------------------------------------------------------------------

const LabelColor* ColorTable::find(int64_t id) const {
  auto it = std::lower_bound(entries_.begin(), entries_.end(), id,
                             [](const LabelColor& c, int64_t v) { return c.id < v; });
  return it != entries_.end() && it->id == id ? &*it : nullptr;
}

}  // namespace octvol
