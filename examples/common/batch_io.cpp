#include "common/batch_io.h"

#include <cmath>
#include <cstdio>
#include <map>

#include "common/npy.h"

namespace sharp::tools {

const char* const kBatchKeys[17] = {
    "x_positions_diff", "x_velocity_diff", "x_valid_mask",   "x_key_valid_mask",    "x_attr",   "x_centers",
    "x_angles",         "lane_positions",  "lane_centers",   "lane_angles",         "lane_valid_mask",
    "lane_key_valid_mask", "agent_ids",    "lane_ids",       "origin",              "theta",    "timestamp"};

namespace {

// Expected shape: each entry a named dimension ('B','N','M','T','P') or a literal.
struct Dim {
  char symbol;  // 0 for a literal
  int64_t value;
};

class Reader {
 public:
  Reader(const std::string& dir, const BatchLimits& limits) : dir_(dir), limits_(limits) {}

  const std::string& error() const { return error_; }
  int64_t sym(char c) const {
    auto it = syms_.find(c);
    return it == syms_.end() ? -1 : it->second;
  }

  // Loads `key`, checks its rank and dimensions (binding unknown symbols).
  bool Load(const char* key, std::initializer_list<Dim> dims, NpyArray* a) {
    const std::string path = dir_ + "/" + key + ".npy";
    std::string why;
    if (!ReadNpy(path, a, &why)) return Fail(why);
    if (a->rank() != static_cast<int>(dims.size())) {
      return Fail(path + ": rank " + std::to_string(a->rank()) + " (shape " + a->ShapeString() + "), expected " +
                  std::to_string(dims.size()) + " (" + Expected(dims) + ")");
    }
    int i = 0;
    for (const Dim& d : dims) {
      const int64_t got = a->shape[static_cast<size_t>(i)];
      if (d.symbol == 0) {
        if (got != d.value) return Fail(path + ": shape " + a->ShapeString() + ", expected " + Expected(dims));
      } else {
        auto it = syms_.find(d.symbol);
        if (it == syms_.end()) {
          if (!Bind(d.symbol, got, path)) return false;
        } else if (it->second != got) {
          return Fail(path + ": shape " + a->ShapeString() + " disagrees with the other tensors (" + Expected(dims) +
                      " with " + Bound() + ")");
        }
      }
      ++i;
    }
    return true;
  }

  bool Float(const char* key, std::initializer_list<Dim> dims, std::vector<float>* out, bool allow_integer = false) {
    NpyArray a;
    if (!Load(key, dims, &a)) return false;
    std::string why;
    if (!ToFloat32(a, out, &why, allow_integer)) return Fail(Path(key) + ": " + why);
    for (size_t i = 0; i < out->size(); ++i) {
      if (!std::isfinite((*out)[i])) {
        return Fail(Path(key) + ": non-finite value at flat index " + std::to_string(i));
      }
    }
    return true;
  }

  bool Bool(const char* key, std::initializer_list<Dim> dims, std::vector<uint8_t>* out) {
    NpyArray a;
    if (!Load(key, dims, &a)) return false;
    std::string why;
    if (!ToBool(a, out, &why)) return Fail(Path(key) + ": " + why);
    return true;
  }

  bool Fail(const std::string& what) {
    error_ = what;
    return false;
  }
  std::string Path(const char* key) const { return dir_ + "/" + key + ".npy"; }

 private:
  bool Bind(char symbol, int64_t value, const std::string& path) {
    switch (symbol) {
      case 'B':
        if (value < 1) return Fail(path + ": batch size B = " + std::to_string(value) + ", need at least 1");
        break;
      case 'N':
        if (value < 1) return Fail(path + ": N = 0 agents; the focal agent is always a token");
        if (value > limits_.max_agents) {
          return Fail(path + ": N = " + std::to_string(value) + " agents exceeds the engine capacity of " +
                      std::to_string(limits_.max_agents) + " (focal agent included)");
        }
        break;
      case 'M':
        if (value < 1) return Fail(path + ": M = 0 lanes; the model needs at least one lane token");
        if (value > limits_.max_lanes) {
          return Fail(path + ": M = " + std::to_string(value) + " lanes exceeds the engine capacity of " +
                      std::to_string(limits_.max_lanes));
        }
        break;
      case 'T':
        if (value != limits_.history_steps) {
          return Fail(path + ": " + std::to_string(value) + " history steps, the model has " +
                      std::to_string(limits_.history_steps));
        }
        break;
      case 'P':
        if (value != limits_.lane_points) {
          return Fail(path + ": " + std::to_string(value) + " points per lane, the model has " +
                      std::to_string(limits_.lane_points));
        }
        break;
      case 'H':
        if (value != limits_.angle_steps) {
          return Fail(path + ": " + std::to_string(value) + " heading entries per agent, the preset has " +
                      std::to_string(limits_.angle_steps));
        }
        break;
      case 'A':
        if (value < 3) return Fail(path + ": x_attr has " + std::to_string(value) + " columns, need at least 3");
        break;
      default:
        break;
    }
    syms_[symbol] = value;
    return true;
  }
  static std::string Expected(std::initializer_list<Dim> dims) {
    std::string s = "[";
    bool first = true;
    for (const Dim& d : dims) {
      if (!first) s += ",";
      first = false;
      s += d.symbol ? std::string(1, d.symbol) : std::to_string(d.value);
    }
    return s + "]";
  }
  std::string Bound() const {
    std::string s;
    for (const auto& kv : syms_) {
      if (!s.empty()) s += " ";
      s += std::string(1, kv.first) + "=" + std::to_string(kv.second);
    }
    return s;
  }

  std::string dir_;
  BatchLimits limits_;
  std::map<char, int64_t> syms_;
  std::string error_;
};

constexpr Dim kB{'B', 0}, kN{'N', 0}, kM{'M', 0}, kT{'T', 0}, kP{'P', 0}, kA{'A', 0}, kH{'H', 0};

bool FileExists(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return false;
  std::fclose(f);
  return true;
}
constexpr Dim Lit(int64_t v) { return Dim{0, v}; }

}  // namespace

bool ReadStepBatch(const std::string& dir, const BatchLimits& limits, StepBatch* s, std::string* error) {
  Reader r(dir, limits);
  auto fail = [&]() {
    *error = r.error();
    return false;
  };
  auto fail_with = [&](const std::string& what) {
    *error = what;
    return false;
  };
  // Agents.
  if (!r.Float("x_positions_diff", {kB, kN, kT, Lit(2)}, &s->x_positions_diff)) return fail();
  if (limits.has_speed || FileExists(r.Path("x_velocity_diff"))) {
    if (!r.Float("x_velocity_diff", {kB, kN, kT}, &s->x_velocity_diff)) return fail();
  } else {  // AV1 / nuScenes batches have no speed feature
    s->x_velocity_diff.assign(s->x_positions_diff.size() / 2, 0.0f);
  }
  if (!r.Bool("x_valid_mask", {kB, kN, kT}, &s->x_valid_mask)) return fail();
  if (!r.Bool("x_key_valid_mask", {kB, kN}, &s->x_key_valid_mask)) return fail();
  {
    NpyArray a;
    if (!r.Load("x_attr", {kB, kN, kA}, &a)) return fail();
    if (a.dtype == NpyDtype::kBool) return fail_with(r.Path("x_attr") + ": dtype |b1 where integer types were expected");
    std::vector<int64_t> attr;
    std::string why;
    if (!ToInt64(a, &attr, &why, /*allow_float=*/true)) return fail_with(r.Path("x_attr") + ": " + why);
    const int64_t A = r.sym('A');
    const size_t rows = attr.size() / static_cast<size_t>(A);
    s->x_type.resize(rows);
    for (size_t i = 0; i < rows; ++i) {
      const int64_t t = attr[i * static_cast<size_t>(A) + 2];
      if (t < 0 || t >= limits.actor_types) {
        return fail_with(r.Path("x_attr") + ": combined type (column 2) " + std::to_string(t) + " at row " +
                      std::to_string(i / static_cast<size_t>(r.sym('N'))) + ", agent " +
                      std::to_string(i % static_cast<size_t>(r.sym('N'))) + " is outside [0, " +
                      std::to_string(limits.actor_types) + ")");
      }
      s->x_type[i] = static_cast<int32_t>(t);
    }
  }
  if (!r.Float("x_centers", {kB, kN, Lit(2)}, &s->x_centers)) return fail();
  if (!r.Float("x_angles", {kB, kN, kH}, &s->x_angles)) return fail();
  {
    // int64 in the official batch (padding 0.2345 became 0); a float tensor is
    // accepted: padding rows may then hold 0.2345 and are truncated to 0, real
    // agents must carry integral ids.
    NpyArray a;
    if (!r.Load("agent_ids", {kB, kN}, &a)) return fail();
    s->agent_ids.resize(static_cast<size_t>(a.NumElements()));
    const bool is_float = a.dtype == NpyDtype::kFloat32 || a.dtype == NpyDtype::kFloat64;
    if (a.dtype == NpyDtype::kBool) return fail_with(r.Path("agent_ids") + ": dtype |b1 where ids were expected");
    for (int64_t i = 0; i < a.NumElements(); ++i) {
      if (!is_float) {
        s->agent_ids[static_cast<size_t>(i)] = a.GetInt64(i);
        continue;
      }
      const double v = a.GetDouble(i);
      const bool real = s->x_key_valid_mask[static_cast<size_t>(i)] != 0;
      if (!std::isfinite(v) || std::fabs(v) > 9.0e15 || (real && v != std::floor(v))) {
        return fail_with(r.Path("agent_ids") + ": id " + std::to_string(v) + " of a valid agent (flat index " +
                      std::to_string(i) + ") is not an integer");
      }
      s->agent_ids[static_cast<size_t>(i)] = static_cast<int64_t>(v);
    }
  }
  // Lanes.
  if (!r.Float("lane_positions", {kB, kM, kP, Lit(2)}, &s->lane_positions)) return fail();
  if (!r.Float("lane_centers", {kB, kM, Lit(2)}, &s->lane_centers)) return fail();
  if (!r.Float("lane_angles", {kB, kM}, &s->lane_angles)) return fail();
  if (!r.Bool("lane_valid_mask", {kB, kM, kP}, &s->lane_valid_mask)) return fail();
  if (!r.Bool("lane_key_valid_mask", {kB, kM}, &s->lane_key_valid_mask)) return fail();
  if (!r.Float("lane_ids", {kB, kM}, &s->lane_ids, /*allow_integer=*/true)) return fail();
  // Frame of each row.
  if (!r.Float("origin", {kB, Lit(2)}, &s->origin)) return fail();
  if (!r.Float("theta", {kB}, &s->theta)) return fail();
  if (!r.Float("timestamp", {kB}, &s->timestamp)) return fail();

  s->B = static_cast<int>(r.sym('B'));
  s->N = static_cast<int>(r.sym('N'));
  s->M = static_cast<int>(r.sym('M'));
  s->T = static_cast<int>(r.sym('T'));
  s->P = static_cast<int>(r.sym('P'));
  s->H = static_cast<int>(r.sym('H'));
  return true;
}

}  // namespace sharp::tools
