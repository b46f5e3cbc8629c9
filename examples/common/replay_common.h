// Pieces shared by the single-agent and the multi-agent replay of sharp_replay:
// the output hash, the golden check, and the SVG canvas with the scene layers
// (lanes, observed histories, scale bar). Host tool code (allocates).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/npy.h"
#include "common/scenario_file.h"
#include "sharp/scene/scene_input.h"
#include "sharp_platform/file.h"

namespace sharp::tools {

inline constexpr int kReplayMaxTime = 10;  // prediction times 1 .. 10 s

// sharp_replay's command line.
struct ReplayOptions {
  std::string scenario;
  std::string weights;
  std::string svg_dir;
  std::string dump_dir;
  std::string golden;
  int last_time = kReplayMaxTime;
  bool last_time_given = false;
  bool multi_agent = false;
  bool help = false;
};

// sharp_replay --multi-agent (sharp_replay_ma.cpp); returns the exit status.
int ReplayMultiAgent(const ReplayOptions& opt, const Scenario& sc, const platform::AlignedFile& blob_file,
                     bool biased);

// printf into a std::string.
std::string Fmt(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

// FNV-1a 64 over native little-endian bytes.
struct Hasher {
  uint64_t h = kFnvOffset;
  template <class T>
  void Add(const T& v) {
    h = Fnv1a64(&v, sizeof v, h);
  }
  void Bytes(const void* p, size_t n) { h = Fnv1a64(p, n, h); }
};

// --golden FILE: the first line that is not empty and not a '#' comment holds
// 16 lower-case hex digits. Prints the comparison; returns 0 (match), 1
// (unreadable file) or 3 (mismatch).
int CheckGolden(const std::string& path, uint64_t hash, const char* tool);

struct Box {
  double minx = 1e300, miny = 1e300, maxx = -1e300, maxy = -1e300;
  void Add(double x, double y);  // non-finite points are ignored
  bool empty() const { return !(minx <= maxx); }
};

// World -> pixel mapping of a square view.
class SvgCanvas {
 public:
  SvgCanvas(const Box& box, double width_px);
  double X(double x) const { return (x - box_.minx) * scale_; }
  double Y(double y) const { return (box_.maxy - y) * scale_; }
  double width() const { return width_; }
  double height() const { return height_; }
  double scale() const { return scale_; }
  // Appends " x,y" (no leading space for the first point).
  void Point(std::string* s, double x, double y) const;

 private:
  Box box_;
  double scale_, width_, height_;
};

// The view of `content` (falls back to the lanes, then the origin): a 15 m
// margin, squared to the longer side, at least 80 m across; 960 px wide.
SvgCanvas MakeCanvas(Box content, const Scenario& sc);

extern const char* const kTargetColors[6];

// <?xml ...><svg ...><title/><rect background/>; `caption_px` below the map.
void SvgOpen(std::string* o, const SvgCanvas& cv, double caption_px, const std::string& title);
// <g id="lanes">: every lane centerline.
void SvgLanes(std::string* o, const SvgCanvas& cv, const Scenario& sc);
// <g id="histories">: every track's observed window; the tracks in `highlight`
// (id, colour) drawn in their colour with a larger current-position dot.
void SvgHistories(std::string* o, const SvgCanvas& cv, const scene::SceneInput& scene,
                  const std::vector<std::pair<int64_t, const char*>>& highlight);
// A 20 m scale bar above the caption line y0.
void SvgScaleBar(std::string* o, const SvgCanvas& cv, double y0);
bool WriteTextFile(const std::string& path, const std::string& text, std::string* error);

}  // namespace sharp::tools
