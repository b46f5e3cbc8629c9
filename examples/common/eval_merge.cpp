// See eval_merge.h.
#include "common/eval_merge.h"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <system_error>

#include "common/tool_files.h"
#include "sharp/metrics/ma_metrics.h"

namespace sharp::tools {
namespace {

constexpr int kTimes = kReplayMaxTime;

bool ReadText(const std::string& path, std::string* text) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  std::ostringstream ss;
  ss << f.rdbuf();
  *text = ss.str();
  return static_cast<bool>(f) || f.eof();
}

std::string EngineHash(const EvalRecord& r, const EvalEngine& e) {
  if (!r.error.empty()) return "error";
  return e.present ? Hex16(e.hash) : "-";
}

std::string ManifestLine(const EvalRecord& r) {
  return r.scenario_id + " " + EngineHash(r, r.sa) + " " + EngineHash(r, r.ma);
}

void AppendSteps(std::string* o, const EvalRecord& r) {
  if (!r.error.empty()) {
    *o += r.scenario_id + " error\n";
    return;
  }
  for (int e = 0; e < 2; ++e) {
    const EvalEngine& eng = e == 0 ? r.sa : r.ma;
    if (!eng.present) continue;
    for (const EvalStep& s : eng.steps) {
      *o += Fmt("%s %s %d %s %s", r.scenario_id.c_str(), e == 0 ? "sa" : "ma", s.t, s.status.c_str(),
                Hex16(s.hash).c_str());
      if (e == 1) *o += " worlds/" + Hex16(s.worlds_hash);
      for (const EvalTarget& t : s.targets) {
        *o += Fmt(" %" PRId64 "/%s/%s/%s", t.id, t.role.c_str(), t.status.c_str(), Hex16(t.hash).c_str());
      }
      *o += "\n";
    }
  }
}

std::string Identity(const EvalRecord& r) {
  std::string s = ManifestLine(r) + "\n";
  AppendSteps(&s, r);
  return s;
}

// ------------------------------------------------------------------ metrics
struct SaSums {
  int64_t n = 0;
  double ade1 = 0, fde1 = 0, ade6 = 0, fde6 = 0, brier6 = 0;
  int64_t mr1 = 0, mr6 = 0;
  void Add(const TargetMetrics& m) {
    ++n;
    ade1 += m.ade1;
    fde1 += m.fde1;
    ade6 += m.ade6;
    fde6 += m.fde6;
    brier6 += m.brier6;
    mr1 += m.mr1;
    mr6 += m.mr6;
  }
};

struct MaSums {
  metrics::MaMetricsSums pooled;  // the official accumulation (actorMR pooled over agents)
  double sum_scene_mr = 0.0;      // for the mean of per-scene actorMR
  void Add(const EvalMaMetrics& x) {
    metrics::MaSceneMetrics m{};
    m.horizon = x.horizon;
    m.num_agents = x.agents;
    m.missed = x.missed;
    m.best_world = x.best_world;
    m.avg_min_ade = x.avg_min_ade;
    m.avg_min_fde = x.avg_min_fde;
    m.avg_brier_min_fde = x.avg_brier_min_fde;
    m.actor_mr = x.actor_mr;
    pooled.Add(m);
    sum_scene_mr += x.actor_mr;
  }
};

struct Tables {
  SaSums sa[kTimes + 1], sa_all;
  MaSums ma[kTimes + 1], ma_all, ma_last;
  std::map<std::string, int64_t> sa_step_status, sa_target_status, ma_step_status, ma_row_status;
  int64_t scenarios = 0, errors = 0, sa_steps = 0, ma_steps = 0;
  bool has_sa = false, has_ma = false;
};

Tables Accumulate(const std::vector<EvalRecord>& recs) {
  Tables tb;
  for (const EvalRecord& r : recs) {  // sorted: the sums are the same bits for any sharding
    ++tb.scenarios;
    if (!r.error.empty()) {
      ++tb.errors;
      continue;
    }
    if (r.sa.present) {
      tb.has_sa = true;
      for (const EvalStep& s : r.sa.steps) {
        ++tb.sa_steps;
        ++tb.sa_step_status[s.status];
        for (const EvalTarget& t : s.targets) {
          ++tb.sa_target_status[t.status];
          if (t.metrics.horizon > 0 && s.t >= 1 && s.t <= kTimes) {
            tb.sa[s.t].Add(t.metrics);
            tb.sa_all.Add(t.metrics);
          }
        }
      }
    }
    if (r.ma.present) {
      tb.has_ma = true;
      const EvalStep* last = nullptr;
      for (const EvalStep& s : r.ma.steps) {
        ++tb.ma_steps;
        ++tb.ma_step_status[s.status];
        for (const EvalTarget& t : s.targets) ++tb.ma_row_status[t.status];
        if (s.ma.valid && s.t >= 1 && s.t <= kTimes) {
          tb.ma[s.t].Add(s.ma);
          tb.ma_all.Add(s.ma);
          last = &s;
        }
      }
      if (last) tb.ma_last.Add(last->ma);
    }
  }
  return tb;
}

std::string F4(double v) { return std::isfinite(v) ? Fmt("%.4f", v) : "-"; }
std::string J(double v) { return std::isfinite(v) ? Fmt("%.17g", v) : "null"; }

std::string SaRowMd(const std::string& label, const SaSums& s) {
  const double n = static_cast<double>(s.n);
  return Fmt("| %s | %" PRId64 " | %s | %s | %s | %s | %s | %s | %s |\n", label.c_str(), s.n, F4(s.ade1 / n).c_str(),
             F4(s.fde1 / n).c_str(), F4(s.mr1 / n).c_str(), F4(s.ade6 / n).c_str(), F4(s.fde6 / n).c_str(),
             F4(s.mr6 / n).c_str(), F4(s.brier6 / n).c_str());
}
std::string SaRowJson(const std::string& label, const SaSums& s) {
  const double n = static_cast<double>(s.n);
  return Fmt("{\"t\": %s, \"predictions\": %" PRId64 ", \"minADE1\": %s, \"minFDE1\": %s, \"MR1\": %s, "
             "\"minADE6\": %s, \"minFDE6\": %s, \"MR6\": %s, \"brierMinFDE6\": %s}",
             label.c_str(), s.n, J(s.ade1 / n).c_str(), J(s.fde1 / n).c_str(), J(s.mr1 / n).c_str(),
             J(s.ade6 / n).c_str(), J(s.fde6 / n).c_str(), J(s.mr6 / n).c_str(), J(s.brier6 / n).c_str());
}
std::string MaRowMd(const std::string& label, const MaSums& s) {
  const auto& p = s.pooled;
  const double n = static_cast<double>(p.scenes);
  return Fmt("| %s | %" PRId64 " | %" PRId64 " | %s | %s | %s | %s | %s |\n", label.c_str(), p.scenes, p.agents,
             F4(p.AvgMinAde()).c_str(), F4(p.AvgMinFde()).c_str(), F4(p.ActorMr()).c_str(),
             F4(s.sum_scene_mr / n).c_str(), F4(p.AvgBrierMinFde()).c_str());
}
std::string MaRowJson(const std::string& label, const MaSums& s) {
  const auto& p = s.pooled;
  const double n = static_cast<double>(p.scenes);
  return Fmt("{\"t\": %s, \"scenes\": %" PRId64 ", \"agents\": %" PRId64 ", \"missed\": %" PRId64
             ", \"avgMinADE\": %s, \"avgMinFDE\": %s, \"actorMR_pooled\": %s, \"actorMR_scene_mean\": %s, "
             "\"avgBrierMinFDE\": %s}",
             label.c_str(), p.scenes, p.agents, p.missed, J(p.AvgMinAde()).c_str(), J(p.AvgMinFde()).c_str(),
             J(p.ActorMr()).c_str(), J(s.sum_scene_mr / n).c_str(), J(p.AvgBrierMinFde()).c_str());
}

std::string CountsMd(const char* title, const std::map<std::string, int64_t>& m) {
  std::string o = Fmt("%s:", title);
  for (const auto& kv : m) o += Fmt(" %s %" PRId64 ",", kv.first.c_str(), kv.second);
  if (!m.empty()) o.pop_back();
  return o + "\n";
}
std::string CountsJson(const std::map<std::string, int64_t>& m) {
  std::string o = "{";
  for (const auto& kv : m) o += Fmt("%s\"%s\": %" PRId64, o.size() > 1 ? ", " : "", kv.first.c_str(), kv.second);
  return o + "}";
}

std::string MetricsMd(const Tables& tb, const std::string& sa_w, const std::string& ma_w) {
  std::string o = "# sharp_eval metrics\n\n";
  o += Fmt("%" PRId64 " scenarios (%" PRId64 " could not be replayed); weights sa %s, ma %s.\n", tb.scenarios,
           tb.errors, sa_w.c_str(), ma_w.c_str());
  o += "Means over predictions (SA) or scenes (MA), accumulated in scenario-id order. No times here: see "
       "timing.md.\n";
  if (tb.has_sa) {
    o += "\n## Single-agent (focal + scored targets, every prediction time)\n\n";
    o += "minADE/minFDE over the k = 1 / 6 most probable modes on the first H ground-truth points (H <= 100); "
         "MR: final error of all k modes > 2 m; brier-minFDE6 as av2-api.\n\n";
    o += "| t (s) | predictions | minADE1 | minFDE1 | MR1 | minADE6 | minFDE6 | MR6 | brier-minFDE6 |\n"
         "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (int t = 1; t <= kTimes; ++t) {
      if (tb.sa[t].n) o += SaRowMd(std::to_string(t), tb.sa[t]);
    }
    o += SaRowMd("all", tb.sa_all);
    o += "\n" + Fmt("%" PRId64 " steps. ", tb.sa_steps) + CountsMd("Step statuses", tb.sa_step_status);
    o += CountsMd("Target statuses", tb.sa_target_status);
  }
  if (tb.has_ma) {
    o += "\n## Multi-agent (scene metrics of the consistency module's K worlds)\n\n";
    o += "One scene = one scenario at one prediction time. avgMinADE/avgMinFDE/avgBrierMinFDE: mean over scenes. "
         "actorMR pooled: missed agents / agents (MaMetricsSums, the torchmetrics state over a whole split); "
         "actorMR scene mean: mean of the per-scene values (what the official eval.py prints when every scene is "
         "its own call). \"official\": each scenario's last step with metrics (the official evaluation scores the "
         "last split point).\n\n";
    o += "| t (s) | scenes | agents | avgMinADE | avgMinFDE | actorMR pooled | actorMR scene mean | avgBrierMinFDE |\n"
         "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (int t = 1; t <= kTimes; ++t) {
      if (tb.ma[t].pooled.scenes) o += MaRowMd(std::to_string(t), tb.ma[t]);
    }
    o += MaRowMd("all", tb.ma_all);
    o += MaRowMd("official", tb.ma_last);
    o += "\n" + Fmt("%" PRId64 " steps. ", tb.ma_steps) + CountsMd("Step statuses", tb.ma_step_status);
    o += CountsMd("Row statuses", tb.ma_row_status);
  }
  return o;
}

std::string MetricsJson(const Tables& tb, const std::string& sa_w, const std::string& ma_w) {
  std::string o = "{\n  \"format\": \"sharp-eval-metrics 1\",\n";
  o += Fmt("  \"scenarios\": %" PRId64 ",\n  \"errors\": %" PRId64 ",\n  \"weights\": {\"sa\": \"%s\", \"ma\": \"%s\"}",
           tb.scenarios, tb.errors, sa_w.c_str(), ma_w.c_str());
  if (tb.has_sa) {
    o += ",\n  \"sa\": {\n    \"per_time\": [";
    bool first = true;
    for (int t = 1; t <= kTimes; ++t) {
      if (!tb.sa[t].n) continue;
      o += Fmt("%s\n      %s", first ? "" : ",", SaRowJson(std::to_string(t), tb.sa[t]).c_str());
      first = false;
    }
    o += Fmt("],\n    \"all\": %s,\n    \"steps\": %" PRId64 ",\n    \"step_statuses\": %s,\n"
             "    \"target_statuses\": %s\n  }",
             SaRowJson("null", tb.sa_all).c_str(), tb.sa_steps, CountsJson(tb.sa_step_status).c_str(),
             CountsJson(tb.sa_target_status).c_str());
  }
  if (tb.has_ma) {
    o += ",\n  \"ma\": {\n    \"per_time\": [";
    bool first = true;
    for (int t = 1; t <= kTimes; ++t) {
      if (!tb.ma[t].pooled.scenes) continue;
      o += Fmt("%s\n      %s", first ? "" : ",", MaRowJson(std::to_string(t), tb.ma[t]).c_str());
      first = false;
    }
    o += Fmt("],\n    \"all\": %s,\n    \"official_last_step\": %s,\n    \"steps\": %" PRId64
             ",\n    \"step_statuses\": %s,\n    \"row_statuses\": %s\n  }",
             MaRowJson("null", tb.ma_all).c_str(), MaRowJson("null", tb.ma_last).c_str(), tb.ma_steps,
             CountsJson(tb.ma_step_status).c_str(), CountsJson(tb.ma_row_status).c_str());
  }
  return o + "\n}\n";
}

// ------------------------------------------------------------------ timing
struct TimeStats {
  int64_t n = 0;
  double total = 0, mean = 0, p50 = 0, p90 = 0, max = 0;
};
TimeStats Stats(std::vector<double> v) {
  TimeStats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.n = static_cast<int64_t>(v.size());
  for (double x : v) s.total += x;
  s.mean = s.total / static_cast<double>(s.n);
  s.p50 = v[v.size() / 2];
  s.p90 = v[std::min(v.size() - 1, v.size() * 9 / 10)];
  s.max = v.back();
  return s;
}

void WriteTiming(const std::vector<EvalRecord>& recs, std::string* md, std::string* json) {
  std::vector<double> scen, sa, ma;
  std::vector<std::pair<double, std::string>> slow;
  for (const EvalRecord& r : recs) {
    scen.push_back(r.scenario_ms);
    slow.push_back({r.scenario_ms, r.scenario_id});
    for (const EvalStep& s : r.sa.steps) sa.push_back(s.ms);
    for (const EvalStep& s : r.ma.steps) ma.push_back(s.ms);
  }
  std::sort(slow.begin(), slow.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  const TimeStats a = Stats(scen), b = Stats(sa), c = Stats(ma);
  auto row = [](const char* what, const TimeStats& s) {
    return Fmt("| %s | %" PRId64 " | %.1f | %.2f | %.2f | %.2f | %.2f |\n", what, s.n, s.total, s.mean, s.p50, s.p90,
               s.max);
  };
  *md = "# sharp_eval timing\n\nWall-clock times (ms) as the records hold them: they depend on the machine and its "
        "load and are not part of the manifest or the metrics.\n\n"
        "| what | n | total | mean | p50 | p90 | max |\n| --- | --- | --- | --- | --- | --- | --- |\n";
  *md += row("scenario (read + replay)", a) + row("WorldEngine::Step (all targets)", b) +
         row("MultiAgentWorldEngine::Step", c);
  *md += "\nSlowest scenarios:";
  for (size_t i = 0; i < slow.size() && i < 5; ++i) *md += Fmt(" %s (%.1f ms)", slow[i].second.c_str(), slow[i].first);
  *md += "\n";
  auto obj = [](const TimeStats& s) {
    return Fmt("{\"n\": %" PRId64 ", \"total\": %.3f, \"mean\": %.3f, \"p50\": %.3f, \"p90\": %.3f, \"max\": %.3f}", s.n,
               s.total, s.mean, s.p50, s.p90, s.max);
  };
  *json = Fmt("{\n  \"format\": \"sharp-eval-timing 1\",\n  \"scenario_ms\": %s,\n  \"sa_step_ms\": %s,\n"
              "  \"ma_step_ms\": %s\n}\n",
              obj(a).c_str(), obj(b).c_str(), obj(c).c_str());
}

std::string WeightsOf(const std::vector<EvalRecord>& recs, bool ma) {
  for (const EvalRecord& r : recs) {
    const EvalEngine& e = ma ? r.ma : r.sa;
    if (e.present) return e.weights;
  }
  return "-";
}

// ------------------------------------------------------------------ check
struct ManifestEntry {
  std::string sa, ma;
};

struct StepLine {
  std::string engine, status, hash, worlds;
  int t = 0;
  std::vector<std::string> targets;  // id/role/status/hash
};

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string w;
  while (in >> w) out.push_back(w);
  return out;
}

std::map<std::string, std::vector<StepLine>> ParseSteps(const std::string& text) {
  std::map<std::string, std::vector<StepLine>> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> f = Split(line);
    if (f.size() < 2) continue;
    std::vector<StepLine>& v = out[f[0]];
    if (f.size() < 5) continue;  // "<id> error"
    StepLine s;
    s.engine = f[1];
    s.t = std::atoi(f[2].c_str());
    s.status = f[3];
    s.hash = f[4];
    size_t i = 5;
    if (s.engine == "ma" && i < f.size() && f[i].rfind("worlds/", 0) == 0) s.worlds = f[i++].substr(7);
    for (; i < f.size(); ++i) s.targets.push_back(f[i]);
    v.push_back(std::move(s));
  }
  return out;
}

std::string TargetName(const std::string& tok) {
  const std::vector<std::string> p = [&] {
    std::vector<std::string> v;
    size_t a = 0;
    for (;;) {
      const size_t b = tok.find('/', a);
      v.push_back(tok.substr(a, b == std::string::npos ? std::string::npos : b - a));
      if (b == std::string::npos) break;
      a = b + 1;
    }
    return v;
  }();
  if (p.size() != 4) return tok;
  return "target " + p[0] + " (" + p[1] + ", " + p[2] + ")";
}

// The first difference of one engine's steps, or "".
std::string FirstStepDiff(const std::vector<StepLine>& want, const std::vector<StepLine>& got, const char* engine) {
  std::vector<const StepLine*> w, g;
  for (const auto& s : want) {
    if (s.engine == engine) w.push_back(&s);
  }
  for (const auto& s : got) {
    if (s.engine == engine) g.push_back(&s);
  }
  for (size_t i = 0; i < std::max(w.size(), g.size()); ++i) {
    if (i >= w.size()) return Fmt("%s: step t=%d s only in the run", engine, g[i]->t);
    if (i >= g.size()) return Fmt("%s: step t=%d s only in the manifest", engine, w[i]->t);
    const StepLine& a = *w[i];
    const StepLine& b = *g[i];
    if (a.t != b.t) return Fmt("%s: step %zu is t=%d s in the manifest, t=%d s in the run", engine, i, a.t, b.t);
    const std::string at = Fmt("%s step t=%d s", engine, a.t);
    if (a.status != b.status) return at + ": step status " + a.status + " -> " + b.status;
    for (size_t j = 0; j < std::max(a.targets.size(), b.targets.size()); ++j) {
      if (j >= a.targets.size()) return at + ": " + TargetName(b.targets[j]) + " only in the run";
      if (j >= b.targets.size()) return at + ": " + TargetName(a.targets[j]) + " only in the manifest";
      if (a.targets[j] != b.targets[j]) {
        const std::string na = TargetName(a.targets[j]), nb = TargetName(b.targets[j]);
        return at + ": " + (na == nb ? na + ": outputs differ" : na + " -> " + nb);
      }
    }
    if (a.worlds != b.worlds) return at + ": worlds differ (every row the same)";
    if (a.hash != b.hash) return at + ": step part differs (time, status or counts)";
  }
  return "";
}

}  // namespace

bool LoadRecords(const std::vector<std::string>& dirs, std::vector<EvalRecord>* out, std::string* error) {
  std::vector<std::string> files;
  for (const std::string& d : dirs) {
    std::error_code ec;
    std::filesystem::directory_iterator it(d, ec);
    if (ec) {
      *error = d + ": cannot list (" + ec.message() + ")";
      return false;
    }
    for (const auto& e : it) {
      if (e.path().extension() == ".json" && e.is_regular_file(ec)) files.push_back(e.path().string());
    }
  }
  std::sort(files.begin(), files.end());
  std::map<std::string, std::pair<std::string, std::string>> seen;  // id -> (file, identity)
  out->clear();
  for (const std::string& f : files) {
    std::string text, why;
    if (!ReadText(f, &text)) {
      *error = f + ": cannot read";
      return false;
    }
    EvalRecord r;
    if (!RecordFromJson(text, &r, &why)) {
      *error = f + ": " + why;
      return false;
    }
    const std::string id = Identity(r);
    auto it = seen.find(r.scenario_id);
    if (it != seen.end()) {
      if (it->second.second != id) {
        *error = "scenario " + r.scenario_id + " has records with different bits: " + it->second.first + " and " + f;
        return false;
      }
      continue;  // the same scenario evaluated twice (e.g. a rerun shard): one is enough
    }
    seen[r.scenario_id] = {f, id};
    out->push_back(std::move(r));
  }
  std::sort(out->begin(), out->end(),
            [](const EvalRecord& a, const EvalRecord& b) { return a.scenario_id < b.scenario_id; });
  return true;
}

std::string ManifestText(const std::vector<EvalRecord>& recs) {
  std::string o = "# sharp-eval manifest 1\n";
  o += "# weights sa " + WeightsOf(recs, false) + " ma " + WeightsOf(recs, true) + "\n";
  o += Fmt("# scenarios %zu\n", recs.size());
  o += "# scenario_id sa_hash ma_hash (sharp_replay's hash: lines; - not run)\n";
  for (const EvalRecord& r : recs) o += ManifestLine(r) + "\n";
  return o;
}

std::string StepsText(const std::vector<EvalRecord>& recs) {
  std::string o = "# sharp-eval steps 1\n";
  o += "# scenario_id engine t status step_hash [worlds/<hash>] track_id/role/status/hash ...\n";
  for (const EvalRecord& r : recs) AppendSteps(&o, r);
  return o;
}

int MergeRecords(const std::vector<EvalRecord>& recs, const std::string& out_dir) {
  std::string error;
  // One set of weights per engine: records of other weights are another evaluation.
  for (int e = 0; e < 2; ++e) {
    const std::string w = WeightsOf(recs, e == 1);
    for (const EvalRecord& r : recs) {
      const EvalEngine& eng = e == 1 ? r.ma : r.sa;
      if (eng.present && eng.weights != w) {
        std::fprintf(stderr, "sharp_eval merge: %s was replayed with other %s weights (%s, not %s)\n",
                     r.scenario_id.c_str(), e ? "ma" : "sa", eng.weights.c_str(), w.c_str());
        return 1;
      }
    }
  }
  const Tables tb = Accumulate(recs);
  const std::string sa_w = WeightsOf(recs, false), ma_w = WeightsOf(recs, true);
  std::string timing_md, timing_json;
  WriteTiming(recs, &timing_md, &timing_json);
  if (!MakeDir(out_dir, &error) || !WriteTextFile(out_dir + "/manifest.txt", ManifestText(recs), &error) ||
      !WriteTextFile(out_dir + "/manifest.steps.txt", StepsText(recs), &error) ||
      !WriteTextFile(out_dir + "/metrics.md", MetricsMd(tb, sa_w, ma_w), &error) ||
      !WriteTextFile(out_dir + "/metrics.json", MetricsJson(tb, sa_w, ma_w), &error) ||
      !WriteTextFile(out_dir + "/timing.md", timing_md, &error) ||
      !WriteTextFile(out_dir + "/timing.json", timing_json, &error)) {
    std::fprintf(stderr, "sharp_eval merge: %s\n", error.c_str());
    return 1;
  }
  std::printf("merge: %zu scenarios (%" PRId64 " errors) -> %s/manifest.txt, manifest.steps.txt, metrics.md, "
              "metrics.json, timing.md, timing.json\n",
              recs.size(), tb.errors, out_dir.c_str());
  return tb.errors ? 1 : 0;
}

std::string StepsPathFor(const std::string& manifest_path) {
  const std::string ext = ".txt";
  if (manifest_path.size() > ext.size() && manifest_path.compare(manifest_path.size() - ext.size(), ext.size(), ext) == 0) {
    return manifest_path.substr(0, manifest_path.size() - ext.size()) + ".steps.txt";
  }
  return manifest_path + ".steps";
}

int CheckRecords(const std::string& manifest_path, const std::vector<EvalRecord>& recs) {
  std::string text;
  if (!ReadText(manifest_path, &text) || text.rfind("# sharp-eval manifest 1\n", 0) != 0) {
    std::fprintf(stderr, "sharp_eval check: %s: cannot read, or not a sharp-eval manifest\n", manifest_path.c_str());
    return 2;
  }
  std::map<std::string, ManifestEntry> want;
  std::string want_weights;
  {
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("# weights ", 0) == 0) want_weights = line.substr(10);
      if (line.empty() || line[0] == '#') continue;
      const std::vector<std::string> f = Split(line);
      if (f.size() != 3) {
        std::fprintf(stderr, "sharp_eval check: %s: bad line \"%s\"\n", manifest_path.c_str(), line.c_str());
        return 2;
      }
      want[f[0]] = {f[1], f[2]};
    }
  }
  std::string steps_text;
  const std::string steps_path = StepsPathFor(manifest_path);
  const bool have_steps = ReadText(steps_path, &steps_text);
  const auto want_steps = ParseSteps(steps_text);
  const auto got_steps = ParseSteps(StepsText(recs));

  const std::string got_weights = "sa " + WeightsOf(recs, false) + " ma " + WeightsOf(recs, true);
  std::printf("check: %s: %zu scenarios; run: %zu records\n", manifest_path.c_str(), want.size(), recs.size());
  if (!want_weights.empty() && want_weights != got_weights) {
    std::printf("note: the weights differ (manifest: %s; run: %s): expect every scenario to change\n",
                want_weights.c_str(), got_weights.c_str());
  }
  if (!have_steps) std::printf("note: %s missing: no step detail\n", steps_path.c_str());
  int changed = 0, missing = 0, added = 0;
  std::map<std::string, const EvalRecord*> got;
  for (const EvalRecord& r : recs) got[r.scenario_id] = &r;
  for (const auto& kv : want) {
    auto it = got.find(kv.first);
    if (it == got.end()) {
      ++missing;
      std::printf("MISSING %s: in the manifest, no record in the run\n", kv.first.c_str());
      continue;
    }
    const EvalRecord& r = *it->second;
    const std::string sa = EngineHash(r, r.sa), ma = EngineHash(r, r.ma);
    if (sa == kv.second.sa && ma == kv.second.ma) continue;
    ++changed;
    std::string where;
    if (have_steps) {
      const auto ws = want_steps.find(kv.first);
      const auto gs = got_steps.find(kv.first);
      static const std::vector<StepLine> kNone;
      const auto& a = ws == want_steps.end() ? kNone : ws->second;
      const auto& b = gs == got_steps.end() ? kNone : gs->second;
      for (const char* e : {"sa", "ma"}) {
        if ((std::string(e) == "sa" ? sa != kv.second.sa : ma != kv.second.ma) && where.empty()) {
          where = FirstStepDiff(a, b, e);
          if (where.empty()) where = std::string(e) + ": hash differs, no step line differs";
        }
      }
    }
    std::printf("CHANGED %s: sa %s -> %s, ma %s -> %s%s%s\n", kv.first.c_str(), kv.second.sa.c_str(), sa.c_str(),
                kv.second.ma.c_str(), ma.c_str(), where.empty() ? "" : "; first difference: ", where.c_str());
  }
  for (const auto& kv : got) {
    if (want.count(kv.first)) continue;
    ++added;
    std::printf("NEW %s: a record not in the manifest\n", kv.first.c_str());
  }
  const bool same = changed == 0 && missing == 0 && added == 0;
  std::printf("check: %d changed, %d missing, %d new: %s\n", changed, missing, added,
              same ? "identical bits" : "DIFFERENT");
  return same ? 0 : 1;
}

}  // namespace sharp::tools
