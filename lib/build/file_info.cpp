#include "lib/build/file_info.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "format/space_unit.h"
#include "format/value_scaling.h"
#include "format/version.h"
#include "format/voxel_type.h"
#include "lib/build/pyramid.h"

namespace octvol {

namespace {

std::string mib(uint64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f MiB", double(bytes) / (1024.0 * 1024.0));
  return buf;
}

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// The letters NIfTI tools (nibabel's aff2axcodes) give an affine: for each voxel
// axis, the world direction it mostly points to (R/L, A/P, S/I in RAS+).
std::string orientationCode(const glm::dmat4& a) {
  static const char kPositive[] = {'R', 'A', 'S'}, kNegative[] = {'L', 'P', 'I'};
  std::string code;
  for (int c = 0; c < 3; ++c) {
    int best = 0;
    for (int r = 1; r < 3; ++r)
      if (std::abs(a[c][r]) > std::abs(a[c][best])) best = r;
    code += a[c][best] >= 0 ? kPositive[best] : kNegative[best];
  }
  return code;
}

nlohmann::json worldJson(const format::OctvFile& f) {
  const format::World w = f.world();
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 4; ++r)
    rows.push_back({w.affine[0][r], w.affine[1][r], w.affine[2][r], w.affine[3][r]});
  return {{"affine", rows},
          {"oriented", w.oriented},
          {"orientation", w.oriented ? orientationCode(w.affine) : std::string("none")},
          {"unit", format::spaceUnitName(w.unit)}};
}

// The percentiles info prints, as fractions of the voxels that are not NaN.
constexpr double kInfoPercentiles[] = {0.01, 0.5, 0.99};

nlohmann::json valuesJson(const format::OctvFile& f) {
  nlohmann::json percentiles = nullptr, histogram = nullptr;
  if (const auto& h = f.histogram()) {
    histogram = {{"bins", h->counts.size()},
                 {"bin_width", h->binWidth()},
                 {"first_edge", h->counts.empty() ? 0.0 : h->lowerEdge(0)},
                 {"nan_voxels", h->nanVoxels},
                 {"pos_inf_voxels", h->posInfVoxels},
                 {"neg_inf_voxels", h->negInfVoxels}};
    if (h->valueVoxels() > 0) {
      percentiles = nlohmann::json::object();
      for (double p : kInfoPercentiles) percentiles[num(100 * p)] = *f.valuePercentile(p);
    }
  }
  return {{"percentiles", percentiles}, {"histogram", histogram}};
}

// "1%: 12, 50%: 340, 99%: 1790 (1024 bins of 2)", or why there are none.
std::string percentilesText(const format::OctvFile& f) {
  const auto& h = f.histogram();
  if (!h)
    return f.header().minor < format::kMinorValues
               ? "none (no histogram: written before format 1.4)"
               : "none (written without a histogram)";
  if (h->valueVoxels() == 0) return "none (every voxel is NaN or Inf)";
  std::string text;
  for (double p : kInfoPercentiles)
    text += (text.empty() ? "" : ", ") + num(100 * p) + "%: " + num(*f.valuePercentile(p));
  return text + " (" + std::to_string(h->counts.size()) + " bins of " + num(h->binWidth()) + ")";
}

struct Counts {
  uint64_t nodes = 0, leaves = 0, outside = 0, homogeneous = 0;
  uint64_t stored = 0, constant = 0, fill = 0, compressed = 0;
};

Counts countTables(const format::OctvFile& f) {
  Counts c;
  c.nodes = f.nodes().size();
  for (const format::Node& n : f.nodes()) {
    if (n.firstChild == format::kNoChildren) ++c.leaves;
    if (n.flags & format::kNodeOutside) ++c.outside;
    if (n.flags & format::kNodeHomogeneous) ++c.homogeneous;
  }
  for (const format::BrickRef& b : f.bricks()) {
    if (b.flags & format::kBrickFill) {
      ++c.fill;
      continue;
    }
    ++c.stored;
    c.compressed += b.bytes;
    if (b.flags & format::kBrickConstant) ++c.constant;
  }
  return c;
}

std::string selectionName(const format::SelectionRecord& s) {
  return std::string(s.name, strnlen(s.name, sizeof(s.name)));
}

uint64_t rawBytes(const format::OctvFile& f) {
  const glm::u32vec3 d = f.dims();
  return uint64_t(d.x) * d.y * d.z * format::voxelBytes(f.voxelType());
}

// Each level's counts: one pass over each level's tables.
std::vector<Counts> countLevels(const format::OctvFile& f) {
  std::vector<Counts> counts;
  for (int k = 0; k < f.levelCount(); ++k) counts.push_back(countTables(f.levelOf(k)));
  return counts;
}

nlohmann::json levelsJson(const format::OctvFile& f, const std::vector<Counts>& counts) {
  nlohmann::json levels = nlohmann::json::array();
  for (int k = 0; k < f.levelCount(); ++k) {
    const format::OctvFile& l = f.levelOf(k);
    const Counts& c = counts[size_t(k)];
    nlohmann::json sels = nlohmann::json::array();
    for (const format::SelectionRecord& s : l.selections())
      sels.push_back({{"name", selectionName(s)},
                      {"blocks", s.blockCount},
                      {"non_empty_voxels", s.nonEmptyVoxels},
                      {"covered_voxels", s.coveredVoxels}});
    const format::FileHeader& h = l.header();
    levels.push_back({{"level", k},
                      {"dims", {h.dims[0], h.dims[1], h.dims[2]}},
                      {"spacing", {h.spacing[0], h.spacing[1], h.spacing[2]}},
                      {"reduction", k == 0 ? "none" : reductionName(f.reduction(k))},
                      {"bricks", l.bricks().size()},
                      {"stored_bricks", c.stored},
                      {"compressed_bytes", c.compressed},
                      {"nodes", c.nodes},
                      {"selections", sels}});
  }
  return levels;
}

void describeLevels(const format::OctvFile& f, const std::vector<Counts>& counts,
                    std::ostringstream& os) {
  if (f.levelCount() == 1) {
    os << "levels       1 (no resolution pyramid)\n";
    return;
  }
  os << "levels       " << f.levelCount() << " (" << reductionName(f.reduction(1))
     << " of 2x2x2 per level)\n";
  char line[256];
  std::snprintf(line, sizeof(line), "  %-5s %-16s %9s %9s %12s %9s  %s\n", "level", "dims",
                "bricks", "stored", "compressed", "nodes", "blocks per selection");
  os << line;
  for (int k = 0; k < f.levelCount(); ++k) {
    const format::OctvFile& l = f.levelOf(k);
    const Counts& c = counts[size_t(k)];
    const glm::u32vec3 d = l.dims();
    const std::string dims =
        std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
    std::string blocks;
    for (const format::SelectionRecord& s : l.selections())
      blocks +=
          (blocks.empty() ? "" : ", ") + selectionName(s) + " " + std::to_string(s.blockCount);
    std::snprintf(line, sizeof(line), "  %-5d %-16s %9zu %9llu %12s %9llu  %s\n", k, dims.c_str(),
                  l.bricks().size(), (unsigned long long)c.stored, mib(c.compressed).c_str(),
                  (unsigned long long)c.nodes, blocks.c_str());
    os << line;
  }
}

}  // namespace

nlohmann::json describeFileJson(const format::OctvFile& f) {
  const format::FileHeader& h = f.header();
  const std::vector<Counts> counts = countLevels(f);
  const Counts& c = counts[0];
  nlohmann::json j;
  j["path"] = f.path();
  j["format_version"] = std::to_string(h.major) + "." + std::to_string(h.minor);
  j["dims"] = {h.dims[0], h.dims[1], h.dims[2]};
  j["voxel_type"] = format::voxelTypeName(f.voxelType());
  j["spacing"] = {h.spacing[0], h.spacing[1], h.spacing[2]};
  j["scaling"] = {{"slope", h.sclSlope}, {"intercept", h.sclInter}};
  j["world"] = worldJson(f);
  j["content"] = format::contentKindName(f.content());
  j["value_range"] = {h.valueMin, h.valueMax};
  const nlohmann::json values = valuesJson(f);
  j["percentiles"] = values["percentiles"];
  j["histogram"] = values["histogram"];
  j["background"] = h.background;
  j["nan_voxels"] = h.nanVoxels;
  j["file_bytes"] = f.fileBytes();
  j["raw_bytes"] = rawBytes(f);
  j["octree"] = {{"root_size", 1u << h.rootLog2},
                 {"leaf_size", 1u << h.leafLog2},
                 {"nodes", c.nodes},
                 {"leaf_nodes", c.leaves},
                 {"homogeneous_nodes", c.homogeneous},
                 {"outside_nodes", c.outside}};
  j["bricks"] = {{"size", f.brickSize()},    {"total", f.bricks().size()},
                 {"stored", c.stored},       {"constant", c.constant},
                 {"fill", c.fill},           {"compressed_bytes", c.compressed},
                 {"zstd_level", h.zstdLevel}};
  nlohmann::json sels = nlohmann::json::array();
  for (const format::SelectionRecord& s : f.selections()) {
    nlohmann::json bySize = nlohmann::json::object();
    nlohmann::json ratios = nlohmann::json::object();
    for (int k = format::kRatioSlots - 1; k >= 0; --k) {
      if (s.ratio[k] > 0) ratios[std::to_string(1 << k)] = s.ratio[k];
      if (s.blocksPerLog2[k] > 0) bySize[std::to_string(1 << k)] = s.blocksPerLog2[k];
    }
    const double emptyInBlocks =
        s.coveredVoxels ? double(s.coveredVoxels - s.nonEmptyVoxels) / double(s.coveredVoxels) : 0;
    const auto [realLo, realHi] = format::valueScaling(h).realRange(s.lo, s.hi);
    sels.push_back({{"name", selectionName(s)},
                    {"lo", s.lo},
                    {"hi", s.hi},
                    {"real_lo", realLo},
                    {"real_hi", realHi},
                    {"blocks", s.blockCount},
                    {"blocks_by_size", bySize},
                    {"ratios", ratios},
                    {"non_empty_voxels", s.nonEmptyVoxels},
                    {"covered_voxels", s.coveredVoxels},
                    {"empty_fraction_in_blocks", emptyInBlocks}});
  }
  j["selections"] = sels;
  j["levels"] = levelsJson(f, counts);
  j["provenance"] = nlohmann::json::parse(f.provenance(), nullptr, false);
  return j;
}

std::string describeFile(const format::OctvFile& f) {
  const format::FileHeader& h = f.header();
  const std::vector<Counts> counts = countLevels(f);
  const Counts& c = counts[0];
  const uint64_t raw = rawBytes(f);
  std::ostringstream os;
  char line[256];
  os << "file         " << f.path() << "\n";
  std::snprintf(line, sizeof(line), "size         %s (raw voxels %s; %.1f%%)\n",
                mib(f.fileBytes()).c_str(), mib(raw).c_str(),
                100.0 * double(f.fileBytes()) / double(raw));
  os << line;
  os << "format       " << h.major << "." << h.minor << "\n";
  os << "dims         " << h.dims[0] << " x " << h.dims[1] << " x " << h.dims[2] << " "
     << format::voxelTypeName(f.voxelType()) << "\n";
  os << "spacing      " << num(h.spacing[0]) << " x " << num(h.spacing[1]) << " x "
     << num(h.spacing[2]) << "\n";
  {
    const format::World w = f.world();
    os << "world        ";
    if (w.oriented)
      os << orientationCode(w.affine) << " (index to world, " << format::spaceUnitName(w.unit)
         << "):";
    else
      os << "no orientation stated (diag(spacing), unit " << format::spaceUnitName(w.unit) << "):";
    for (int r = 0; r < 3; ++r)
      os << (r ? " |" : "") << " " << num(w.affine[0][r]) << " " << num(w.affine[1][r]) << " "
         << num(w.affine[2][r]) << " " << num(w.affine[3][r]);
    os << "\n";
  }
  if (h.sclSlope != 1.0 || h.sclInter != 0.0)
    os << "scaling      physical = stored * " << num(h.sclSlope) << " + " << num(h.sclInter)
       << "\n";
  os << "values       " << num(h.valueMin) << " .. " << num(h.valueMax) << " (background "
     << num(h.background) << ")";
  if (h.nanVoxels) os << ", " << h.nanVoxels << " NaN/Inf voxels (empty)";
  os << "\n";
  os << "content      " << format::contentKindName(f.content())
     << (f.labels() ? " (a label map: 0 unlabelled)" : "") << "\n";
  os << "percentiles  " << percentilesText(f) << "\n";
  os << "octree       root " << (1u << h.rootLog2) << "^3, leaves " << (1u << h.leafLog2)
     << "^3: " << c.nodes << " nodes (" << c.leaves << " leaves, " << c.homogeneous
     << " homogeneous, " << c.outside << " outside)\n";
  std::snprintf(line, sizeof(line),
                "bricks       %u^3: %zu total, %llu stored (%llu constant), %llu fill; %s "
                "compressed (zstd %u)\n",
                f.brickSize(), f.bricks().size(), (unsigned long long)c.stored,
                (unsigned long long)c.constant, (unsigned long long)c.fill,
                mib(c.compressed).c_str(), h.zstdLevel);
  os << line;
  os << "selections   " << f.selections().size() << "\n";
  if (!f.selections().empty()) {
    std::snprintf(line, sizeof(line), "  %-16s %-18s %8s %7s %7s %7s %7s %7s %9s %12s\n", "name",
                  "range", "blocks", "64^3", "32^3", "16^3", "8^3", "4^3", "empty-in", "covered");
    os << line;
    for (const format::SelectionRecord& s : f.selections()) {
      const double emptyIn =
          s.coveredVoxels ? double(s.coveredVoxels - s.nonEmptyVoxels) / double(s.coveredVoxels)
                          : 0.0;
      // In real units, as --range takes them.
      const auto [realLo, realHi] = format::valueScaling(h).realRange(s.lo, s.hi);
      std::string range = num(realLo) + ".." + num(realHi);
      std::snprintf(line, sizeof(line),
                    "  %-16s %-18s %8llu %7llu %7llu %7llu %7llu %7llu %8.1f%% %12llu\n",
                    selectionName(s).c_str(), range.c_str(), (unsigned long long)s.blockCount,
                    (unsigned long long)s.blocksPerLog2[6], (unsigned long long)s.blocksPerLog2[5],
                    (unsigned long long)s.blocksPerLog2[4], (unsigned long long)s.blocksPerLog2[3],
                    (unsigned long long)s.blocksPerLog2[2], 100.0 * emptyIn,
                    (unsigned long long)s.coveredVoxels);
      os << line;
      if (s.blocksPerLog2[1]) os << "    (and " << s.blocksPerLog2[1] << " blocks of 2^3)\n";
    }
  }
  describeLevels(f, counts, os);
  auto prov = nlohmann::json::parse(f.provenance(), nullptr, false);
  if (prov.is_object()) {
    os << "written by   " << prov.value("tool", "?") << " " << prov.value("version", "?") << " ("
       << prov.value("git_revision", "?") << ") at " << prov.value("created_utc", "?") << "\n";
    os << "input        " << prov.value("input", "?") << "\n";
    os << "command      " << prov.value("command_line", "?") << "\n";
  }
  return os.str();
}

}  // namespace octvol
