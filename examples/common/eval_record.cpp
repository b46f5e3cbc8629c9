// See eval_record.h.
#include "common/eval_record.h"

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>

#include "common/eval_json.h"

namespace sharp::tools {

std::string Hex16(uint64_t v) { return Fmt("%016" PRIx64, v); }

bool ParseHex16(const std::string& s, uint64_t* v) {
  if (s.size() != 16 || s.find_first_not_of("0123456789abcdef") != std::string::npos) return false;
  *v = std::strtoull(s.c_str(), nullptr, 16);
  return true;
}

namespace {

// %.17g: reads back as the same double.
std::string Num(double v) { return Fmt("%.17g", v); }

void WriteTimes(std::string* o, const char* key, const EvalEngine& e) {
  const StepTimes t = StepTimeStats(e);
  *o += Fmt(", %s: {\"steps\": %d, \"total\": %.3f, \"mean\": %.3f, \"min\": %.3f, \"p50\": %.3f, \"max\": %.3f}",
            JsonQuote(key).c_str(), t.n, t.total, t.mean, t.min, t.p50, t.max);
}

void WriteEngine(std::string* o, const char* key, const EvalEngine& e, bool ma) {
  *o += Fmt("  %s: ", JsonQuote(key).c_str());
  if (!e.present) {
    *o += "null";
    return;
  }
  *o += Fmt("{\"weights\": \"%s\", \"hash\": \"%s\", \"steps\": [", e.weights.c_str(), Hex16(e.hash).c_str());
  for (size_t s = 0; s < e.steps.size(); ++s) {
    const EvalStep& st = e.steps[s];
    *o += Fmt("%s\n    {\"t\": %d, \"status\": %s, \"hash\": \"%s\"", s ? "," : "", st.t, JsonQuote(st.status).c_str(),
              Hex16(st.hash).c_str());
    if (ma) *o += Fmt(", \"worlds\": \"%s\"", Hex16(st.worlds_hash).c_str());
    *o += Fmt(", \"%s\": [", ma ? "rows" : "targets");
    for (size_t i = 0; i < st.targets.size(); ++i) {
      const EvalTarget& t = st.targets[i];
      *o += Fmt("%s\n      {\"id\": %" PRId64 ", \"role\": %s, \"status\": %s, \"hash\": \"%s\"", i ? "," : "", t.id,
                JsonQuote(t.role).c_str(), JsonQuote(t.status).c_str(), Hex16(t.hash).c_str());
      const TargetMetrics& m = t.metrics;
      if (!ma && m.horizon > 0) {
        *o += Fmt(", \"horizon\": %d, \"minADE1\": %s, \"minFDE1\": %s, \"MR1\": %d, \"minADE6\": %s, \"minFDE6\": %s, "
                  "\"MR6\": %d, \"brierMinFDE6\": %s",
                  m.horizon, Num(m.ade1).c_str(), Num(m.fde1).c_str(), m.mr1, Num(m.ade6).c_str(), Num(m.fde6).c_str(),
                  m.mr6, Num(m.brier6).c_str());
      }
      *o += "}";
    }
    *o += "]";
    if (ma && st.ma.valid) {
      const EvalMaMetrics& m = st.ma;
      *o += Fmt(",\n     \"metrics\": {\"horizon\": %d, \"agents\": %d, \"missed\": %d, \"bestWorld\": %d, "
                "\"avgMinADE\": %s, \"avgMinFDE\": %s, \"actorMR\": %s, \"avgBrierMinFDE\": %s}",
                m.horizon, m.agents, m.missed, m.best_world, Num(m.avg_min_ade).c_str(), Num(m.avg_min_fde).c_str(),
                Num(m.actor_mr).c_str(), Num(m.avg_brier_min_fde).c_str());
    }
    *o += "}";
  }
  *o += "]}";
}

bool Fail(std::string* error, const std::string& why) {
  *error = why;
  return false;
}

bool GetString(const JsonValue& v, const char* key, std::string* out) {
  const JsonValue* m = v.Find(key);
  if (!m || m->type != JsonValue::Type::kString) return false;
  *out = m->text;
  return true;
}
bool GetDouble(const JsonValue& v, const char* key, double* out) {
  const JsonValue* m = v.Find(key);
  if (!m || m->type != JsonValue::Type::kNumber) return false;
  *out = m->number;
  return true;
}
bool GetInt(const JsonValue& v, const char* key, int64_t* out) {
  const JsonValue* m = v.Find(key);
  if (!m || m->type != JsonValue::Type::kNumber) return false;
  char* end = nullptr;
  *out = std::strtoll(m->text.c_str(), &end, 10);
  return end == m->text.c_str() + m->text.size();
}
bool GetInt(const JsonValue& v, const char* key, int* out) {
  int64_t x = 0;
  if (!GetInt(v, key, &x)) return false;
  *out = static_cast<int>(x);
  return true;
}
bool GetHash(const JsonValue& v, const char* key, uint64_t* out) {
  std::string s;
  return GetString(v, key, &s) && ParseHex16(s, out);
}

bool ReadEngine(const JsonValue* e, bool ma, EvalEngine* out, std::string* error) {
  if (!e || e->IsNull()) return true;
  const std::string which = ma ? "ma" : "sa";
  out->present = true;
  const JsonValue* steps = e->Find("steps");
  if (!GetString(*e, "weights", &out->weights) || !GetHash(*e, "hash", &out->hash) || !steps ||
      steps->type != JsonValue::Type::kArray) {
    return Fail(error, which + ": weights, hash or steps missing");
  }
  for (const JsonValue& s : steps->items) {
    EvalStep st;
    const JsonValue* targets = s.Find(ma ? "rows" : "targets");
    if (!GetInt(s, "t", &st.t) || !GetString(s, "status", &st.status) || !GetHash(s, "hash", &st.hash) ||
        (ma && !GetHash(s, "worlds", &st.worlds_hash)) || !targets || targets->type != JsonValue::Type::kArray) {
      return Fail(error, which + ": a step lacks t, status, hash or its targets");
    }
    for (const JsonValue& t : targets->items) {
      EvalTarget tg;
      if (!GetInt(t, "id", &tg.id) || !GetString(t, "role", &tg.role) || !GetString(t, "status", &tg.status) ||
          !GetHash(t, "hash", &tg.hash)) {
        return Fail(error, which + ": a target lacks id, role, status or hash");
      }
      TargetMetrics& m = tg.metrics;
      if (t.Find("horizon") &&
          !(GetInt(t, "horizon", &m.horizon) && GetDouble(t, "minADE1", &m.ade1) && GetDouble(t, "minFDE1", &m.fde1) &&
            GetInt(t, "MR1", &m.mr1) && GetDouble(t, "minADE6", &m.ade6) && GetDouble(t, "minFDE6", &m.fde6) &&
            GetInt(t, "MR6", &m.mr6) && GetDouble(t, "brierMinFDE6", &m.brier6))) {
        return Fail(error, which + ": incomplete target metrics");
      }
      st.targets.push_back(tg);
    }
    if (const JsonValue* m = s.Find("metrics")) {
      EvalMaMetrics& x = st.ma;
      x.valid = GetInt(*m, "horizon", &x.horizon) && GetInt(*m, "agents", &x.agents) &&
                GetInt(*m, "missed", &x.missed) && GetInt(*m, "bestWorld", &x.best_world) &&
                GetDouble(*m, "avgMinADE", &x.avg_min_ade) && GetDouble(*m, "avgMinFDE", &x.avg_min_fde) &&
                GetDouble(*m, "actorMR", &x.actor_mr) && GetDouble(*m, "avgBrierMinFDE", &x.avg_brier_min_fde);
      if (!x.valid) return Fail(error, which + ": incomplete MA metrics");
    }
    out->steps.push_back(std::move(st));
  }
  return true;
}

}  // namespace

StepTimes StepTimeStats(const EvalEngine& e) {
  StepTimes t;
  std::vector<double> v;
  for (const EvalStep& s : e.steps) v.push_back(s.ms);
  if (v.empty()) return t;
  std::sort(v.begin(), v.end());
  t.n = static_cast<int>(v.size());
  for (double x : v) t.total += x;
  t.mean = t.total / t.n;
  t.min = v.front();
  t.max = v.back();
  t.p50 = v[v.size() / 2];
  return t;
}

std::string RecordToJson(const EvalRecord& r) {
  std::string o = "{\n";
  o += Fmt("  \"format\": %s,\n  \"scenario_id\": %s,\n  \"file\": %s,\n  \"error\": %s,\n",
           JsonQuote(kEvalRecordFormat).c_str(), JsonQuote(r.scenario_id).c_str(), JsonQuote(r.file).c_str(),
           r.error.empty() ? "null" : JsonQuote(r.error).c_str());
  WriteEngine(&o, "sa", r.sa, false);
  o += ",\n";
  WriteEngine(&o, "ma", r.ma, true);
  o += ",\n";
  // Per step: each step's time is in its engine's step list order.
  o += Fmt("  \"timing\": {\"scenario_ms\": %.3f", r.scenario_ms);
  WriteTimes(&o, "sa_step_ms", r.sa);
  WriteTimes(&o, "ma_step_ms", r.ma);
  auto list = [&](const char* key, const EvalEngine& e) {
    o += Fmt(", %s: [", JsonQuote(key).c_str());
    for (size_t i = 0; i < e.steps.size(); ++i) o += Fmt("%s%.3f", i ? ", " : "", e.steps[i].ms);
    o += "]";
  };
  list("sa_steps_ms", r.sa);
  list("ma_steps_ms", r.ma);
  o += "}\n}\n";
  return o;
}

bool RecordFromJson(const std::string& text, EvalRecord* r, std::string* error) {
  *r = EvalRecord();
  JsonValue v;
  if (!ParseJson(text, &v, error)) return false;
  std::string format;
  if (!GetString(v, "format", &format) || format != kEvalRecordFormat) {
    return Fail(error, std::string("not a record of format \"") + kEvalRecordFormat + "\"");
  }
  if (!GetString(v, "scenario_id", &r->scenario_id) || !GetString(v, "file", &r->file)) {
    return Fail(error, "scenario_id or file missing");
  }
  GetString(v, "error", &r->error);
  if (!ReadEngine(v.Find("sa"), false, &r->sa, error) || !ReadEngine(v.Find("ma"), true, &r->ma, error)) return false;
  if (const JsonValue* t = v.Find("timing")) {
    GetDouble(*t, "scenario_ms", &r->scenario_ms);
    auto list = [&](const char* key, EvalEngine* e) {
      const JsonValue* l = t->Find(key);
      if (!l || l->type != JsonValue::Type::kArray) return;
      for (size_t i = 0; i < l->items.size() && i < e->steps.size(); ++i) e->steps[i].ms = l->items[i].number;
    };
    list("sa_steps_ms", &r->sa);
    list("ma_steps_ms", &r->ma);
  }
  return true;
}

}  // namespace sharp::tools
