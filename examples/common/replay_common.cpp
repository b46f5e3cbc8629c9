// See replay_common.h.
#include "common/replay_common.h"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <fstream>

namespace sharp::tools {

std::string Fmt(const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  va_list ap2;
  va_copy(ap2, ap);
  const int n = std::vsnprintf(nullptr, 0, fmt, ap);
  va_end(ap);
  std::string out(n > 0 ? static_cast<size_t>(n) : 0, '\0');
  if (n > 0) std::vsnprintf(&out[0], static_cast<size_t>(n) + 1, fmt, ap2);
  va_end(ap2);
  return out;
}

namespace {
bool ReadGolden(const std::string& path, std::string* hex, std::string* error) {
  std::ifstream f(path);
  if (!f) {
    *error = path + ": cannot open";
    return false;
  }
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    const size_t end = line.find_first_of(" \t\r");
    *hex = line.substr(0, end);
    if (hex->size() != 16 || hex->find_first_not_of("0123456789abcdef") != std::string::npos) {
      *error = path + ": first data line is not 16 lower-case hex digits";
      return false;
    }
    return true;
  }
  *error = path + ": no hash line";
  return false;
}
}  // namespace

void PrintStepTiming(const std::vector<double>& step_ms, const std::string& what) {
  if (step_ms.empty()) return;
  double sum = 0.0, mn = step_ms[0], mx = step_ms[0];
  for (double v : step_ms) {
    sum += v;
    mn = std::min(mn, v);
    mx = std::max(mx, v);
  }
  std::printf("timing: %zu steps, %s mean %.1f ms (min %.1f, max %.1f), 1 thread\n", step_ms.size(), what.c_str(),
              sum / static_cast<double>(step_ms.size()), mn, mx);
}

int CheckGolden(const std::string& path, uint64_t hash, const char* tool) {
  std::string want, error;
  if (!ReadGolden(path, &want, &error)) {
    std::fprintf(stderr, "%s: %s\n", tool, error.c_str());
    return 1;
  }
  char got[17];
  std::snprintf(got, sizeof got, "%016" PRIx64, hash);
  if (want == got) {
    std::printf("golden: hash matches %s\n", path.c_str());
    return 0;
  }
  std::printf("golden: MISMATCH: %s holds %s\n", path.c_str(), want.c_str());
  return 3;
}

int FinishReplay(const ReplayOptions& opt, uint64_t hash, int rc) {
  if (!opt.golden.empty()) {
    const int g = CheckGolden(opt.golden, hash, "sharp_replay");
    if (g != 0) rc = g;
  }
  std::printf("hash: %016" PRIx64 "\n", hash);
  return rc;
}

void Box::Add(double x, double y) {
  if (!std::isfinite(x) || !std::isfinite(y)) return;
  minx = std::min(minx, x);
  miny = std::min(miny, y);
  maxx = std::max(maxx, x);
  maxy = std::max(maxy, y);
}

SvgCanvas::SvgCanvas(const Box& box, double width_px) : box_(box) {
  scale_ = width_px / (box.maxx - box.minx);
  width_ = width_px;
  height_ = (box.maxy - box.miny) * scale_;
}

void SvgCanvas::Point(std::string* s, double x, double y) const {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%s%.2f,%.2f", s->empty() ? "" : " ", X(x), Y(y));
  *s += buf;
}

SvgCanvas MakeCanvas(Box box, const Scenario& sc) {
  if (box.empty()) {
    for (const auto& lane : sc.lanes) {
      for (const auto& p : lane.centerline) box.Add(p[0], p[1]);
    }
  }
  if (box.empty()) box.Add(0.0, 0.0);
  const double margin = 15.0;
  box.minx -= margin;
  box.miny -= margin;
  box.maxx += margin;
  box.maxy += margin;
  // Square view (the longer side, at least 80 m), centred on the content.
  const double side = std::max(80.0, std::max(box.maxx - box.minx, box.maxy - box.miny));
  for (int axis = 0; axis < 2; ++axis) {
    double& lo = axis == 0 ? box.minx : box.miny;
    double& hi = axis == 0 ? box.maxx : box.maxy;
    const double c = 0.5 * (lo + hi);
    lo = c - 0.5 * side;
    hi = c + 0.5 * side;
  }
  return SvgCanvas(box, 960.0);
}

const char* const kTargetColors[6] = {"#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"};

void SvgOpen(std::string* o, const SvgCanvas& cv, double caption_px, const std::string& title) {
  *o += "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"no\"?>\n";
  *o += "<!DOCTYPE svg PUBLIC \"-//W3C//DTD SVG 1.1//EN\" \"http://www.w3.org/Graphics/SVG/1.1/DTD/svg11.dtd\">\n";
  *o += Fmt("<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"%.0f\" height=\"%.0f\" "
            "viewBox=\"0 0 %.2f %.2f\">\n",
            cv.width(), cv.height() + caption_px, cv.width(), cv.height() + caption_px);
  *o += "<title>" + title + "</title>\n";
  *o += Fmt("<rect id=\"background\" x=\"0\" y=\"0\" width=\"%.2f\" height=\"%.2f\" fill=\"#fbfbf8\"/>\n", cv.width(),
            cv.height() + caption_px);
}

void SvgLanes(std::string* o, const SvgCanvas& cv, const Scenario& sc) {
  *o += "<g id=\"lanes\" fill=\"none\" stroke=\"#c9c9c9\" stroke-width=\"2\" stroke-linecap=\"round\">\n";
  for (const auto& lane : sc.lanes) {
    std::string pts;
    for (const auto& p : lane.centerline) cv.Point(&pts, p[0], p[1]);
    *o += Fmt("<polyline points=\"%s\"><title>lane %" PRId64 " (%s)</title></polyline>\n", pts.c_str(), lane.lane_id,
              lane.lane_type.c_str());
  }
  *o += "</g>\n";
}

void SvgHistories(std::string* o, const SvgCanvas& cv, const scene::SceneInput& scene,
                  const std::vector<std::pair<int64_t, const char*>>& highlight) {
  constexpr int T = scene::kHistoryFrames;
  *o += "<g id=\"histories\" fill=\"none\" stroke-linecap=\"round\">\n";
  for (int i = 0; i < scene.num_tracks; ++i) {
    const auto& tr = scene.tracks[i];
    const char* color = "#8a8a8a";
    bool is_target = false;
    for (const auto& h : highlight) {
      if (h.first == tr.id) {
        color = h.second;
        is_target = true;
      }
    }
    std::string pts;
    int n = 0;
    for (int f = 0; f < T; ++f) {
      if (!tr.frames[f].valid) continue;
      cv.Point(&pts, tr.frames[f].x, tr.frames[f].y);
      ++n;
    }
    if (n >= 2) *o += Fmt("<polyline points=\"%s\" stroke=\"%s\" stroke-width=\"2.5\"/>\n", pts.c_str(), color);
    const auto& last = tr.frames[T - 1];
    if (last.valid) {
      *o += Fmt("<circle cx=\"%.2f\" cy=\"%.2f\" r=\"%s\" fill=\"%s\" stroke=\"%s\" stroke-width=\"1.5\">"
                "<title>track %" PRId64 " (%s)</title></circle>\n",
                cv.X(last.x), cv.Y(last.y), is_target ? "6" : "3.5", color, is_target ? "#ffffff" : "none", tr.id,
                ObjectTypeName(static_cast<int>(tr.type)));
    }
  }
  *o += "</g>\n";
}

void SvgScaleBar(std::string* o, const SvgCanvas& cv, double y0) {
  const double bar = 20.0 * cv.scale();
  *o += Fmt("<line x1=\"%.2f\" y1=\"%.2f\" x2=\"%.2f\" y2=\"%.2f\" stroke=\"#222222\" stroke-width=\"3\"/>\n"
            "<text x=\"%.2f\" y=\"%.2f\">20 m</text>\n",
            cv.width() - 20 - bar, y0 - 12, cv.width() - 20, y0 - 12, cv.width() - 20 - bar, y0 - 18);
}

bool WriteTextFile(const std::string& path, const std::string& text, std::string* error) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  if (!f) {
    *error = path + ": write error";
    return false;
  }
  return true;
}

std::vector<TargetInfo> ReplayTargets(const Scenario& sc) {
  std::vector<TargetInfo> targets;
  const int f = sc.FindTrack(sc.focal_track_id);
  targets.push_back({sc.tracks[static_cast<size_t>(f)].int_id, f, "focal"});
  for (const auto& s : sc.scored_track_ids) {
    const int i = sc.FindTrack(s);
    targets.push_back({sc.tracks[static_cast<size_t>(i)].int_id, i, "scored"});
  }
  if (targets.size() > static_cast<size_t>(scene::kMaxTargets)) targets.resize(scene::kMaxTargets);
  return targets;
}

std::vector<TargetInfo> OfficialRows(const Scenario& sc) {
  std::vector<TargetInfo> rows;
  const int f = sc.FindTrack(sc.focal_track_id);
  rows.push_back({sc.tracks[static_cast<size_t>(f)].int_id, f, "focal"});
  std::vector<std::string> scored = sc.scored_track_ids;
  std::sort(scored.begin(), scored.end());
  for (const auto& s : scored) {
    const int i = sc.FindTrack(s);
    rows.push_back({sc.tracks[static_cast<size_t>(i)].int_id, i, "scored"});
  }
  return rows;
}

std::vector<std::array<double, 2>> GroundTruth(const ScenarioTrack& track, int end_step, int tf) {
  std::vector<std::array<double, 2>> gt;
  for (int i = 0; i < tf; ++i) {
    const ScenarioState* s = track.At(end_step + i);
    if (s == nullptr) break;
    gt.push_back({s->x, s->y});
  }
  return gt;
}

void RowTarget(const ScenarioTrack& tr, int end_step, int h, const double origin[2], double* out) {
  const bool scored_type = scene::CombinedType(static_cast<scene::ObjectType>(tr.object_type)) != 3;
  for (int i = 0; i < h; ++i) {
    const ScenarioState* s = scored_type ? tr.At(end_step + i) : nullptr;
    out[2 * i] = s ? s->x : origin[0];
    out[2 * i + 1] = s ? s->y : origin[1];
  }
}

}  // namespace sharp::tools
