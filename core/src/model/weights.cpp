#include "sharp/model/weights.h"

#include <cstdio>
#include <cstring>

namespace sharp::model {
namespace {

class Resolver {
 public:
  // snprintf that records a too-long name as a missing tensor.
  template <class... Args>
  void Name(char (&buf)[blob::kTensorNameCapacity + 1], const char* fmt, Args... args) {
    const int n = std::snprintf(buf, sizeof buf, fmt, args...);
    if (n < 0 || n >= static_cast<int>(sizeof buf)) {
      buf[0] = '\0';  // GCOVR_EXCL_LINE generated-names
      status_ = Status::kBlobTensorMissing;  // GCOVR_EXCL_LINE generated-names
    }
  }

  explicit Resolver(const WeightBlob& blob) : blob_(blob) {}
  Status status() const { return status_; }

  // The tensor called `name` with exactly `numel` elements, or null (and a
  // status). A GEMM weight passes `panels`: in the panel form it gets the
  // blob's panels there and null as the result (there is no torch-layout copy).
  const float* Get(const char* name, uint64_t numel, const float** panels = nullptr) {
    if (status_ != Status::kOk) return nullptr;
    for (size_t i = 0; i < blob::kTensorCount; ++i) {
      if (std::strcmp(blob::kTensorTable[i].name, name) != 0) continue;
      const auto id = static_cast<blob::TensorId>(i);
      const float* p = blob_.tensor(id);
      const float* q = panels != nullptr ? blob_.panels(id) : nullptr;
      if (p == nullptr && q == nullptr) {
        status_ = Status::kBlobTensorMissing;  // GCOVR_EXCL_LINE loader-checked
        return nullptr;  // GCOVR_EXCL_LINE loader-checked
      }
      if (blob_.numel(id) != numel) {
        status_ = Status::kBlobTensorShapeMismatch;  // GCOVR_EXCL_LINE loader-checked
        return nullptr;  // GCOVR_EXCL_LINE loader-checked
      }
      if (panels != nullptr) *panels = q;
      return p;
    }
    status_ = Status::kBlobTensorMissing;  // GCOVR_EXCL_LINE generated-names
    return nullptr;  // GCOVR_EXCL_LINE generated-names
  }

  ops::LinearWeights Linear(const char* name, int out, int in, bool bias = true) {
    char w[blob::kTensorNameCapacity + 1], b[blob::kTensorNameCapacity + 1];
    Name(w, "%s.weight", name);
    Name(b, "%s.bias", name);
    ops::LinearWeights l;
    l.weight = Get(w, static_cast<uint64_t>(out) * static_cast<uint64_t>(in), &l.packed);
    l.bias = bias ? Get(b, static_cast<uint64_t>(out)) : nullptr;
    l.out = out;
    l.in = in;
    return l;
  }

  LayerNormWeights Norm(const char* name, int dim) {
    char w[blob::kTensorNameCapacity + 1], b[blob::kTensorNameCapacity + 1];
    Name(w, "%s.weight", name);
    Name(b, "%s.bias", name);
    LayerNormWeights n;
    n.weight = Get(w, static_cast<uint64_t>(dim));
    n.bias = Get(b, static_cast<uint64_t>(dim));
    return n;
  }

  ops::MhaWeights Attention(const char* prefix, int d) {
    char n[blob::kTensorNameCapacity + 1];
    ops::MhaWeights a;
    Name(n, "%s.in_proj_weight", prefix);
    a.in_proj_weight =
        Get(n, 3ull * static_cast<unsigned long long>(d) * static_cast<unsigned long long>(d), &a.in_proj_packed);
    Name(n, "%s.in_proj_bias", prefix);
    a.in_proj_bias = Get(n, 3ull * static_cast<unsigned long long>(d));
    Name(n, "%s.out_proj.weight", prefix);
    a.out_proj_weight =
        Get(n, 1ull * static_cast<unsigned long long>(d) * static_cast<unsigned long long>(d), &a.out_proj_packed);
    Name(n, "%s.out_proj.bias", prefix);
    a.out_proj_bias = Get(n, static_cast<uint64_t>(1ull * static_cast<unsigned long long>(d)));
    return a;
  }

  FeedForwardWeights FeedForward(const char* prefix, int d, int hidden) {
    char n[blob::kTensorNameCapacity + 1];
    FeedForwardWeights f;
    Name(n, "%s.fc1", prefix);
    f.fc1 = Linear(n, hidden, d);
    Name(n, "%s.fc2", prefix);
    f.fc2 = Linear(n, d, hidden);
    return f;
  }

  // The parts every pre-norm block has: norm1, attn, norm2, mlp.
  template <class BlockWeights>
  void BlockParts(const char* prefix, int d, int hidden, BlockWeights* b) {
    char n[blob::kTensorNameCapacity + 1];
    Name(n, "%s.norm1", prefix);
    b->norm1 = Norm(n, d);
    Name(n, "%s.attn", prefix);
    b->attn = Attention(n, d);
    Name(n, "%s.norm2", prefix);
    b->norm2 = Norm(n, d);
    Name(n, "%s.mlp", prefix);
    b->mlp = FeedForward(n, d, hidden);
  }

  TransformerBlockWeights Block(const char* prefix, int d, int hidden) {
    TransformerBlockWeights b;
    BlockParts(prefix, d, hidden, &b);
    return b;
  }

  // A cross-attention block: the norms of its keys/values and keys, then the common parts.
  CrossBlockWeights CrossBlock(const char* prefix, int d, int hidden) {
    char n[blob::kTensorNameCapacity + 1];
    CrossBlockWeights b;
    Name(n, "%s.normkv", prefix);
    b.normkv = Norm(n, d);
    Name(n, "%s.normk", prefix);
    b.normk = Norm(n, d);
    BlockParts(prefix, d, hidden, &b);
    return b;
  }

  TwoLayerWeights TwoLayer(const char* prefix, int in, int hidden, int out) {
    char n[blob::kTensorNameCapacity + 1];
    TwoLayerWeights t;
    Name(n, "%s.0", prefix);
    t.l0 = Linear(n, hidden, in);
    Name(n, "%s.2", prefix);
    t.l2 = Linear(n, out, hidden);
    return t;
  }

  InteractionWeights Interaction(const char* prefix, int d, int hidden, int pose, bool biased, int depth) {
    char n[blob::kTensorNameCapacity + 1];
    InteractionWeights w;
    Name(n, "%s.mln.reduce.0", prefix);
    w.mln.reduce = Linear(n, d, pose);
    Name(n, "%s.mln.gamma", prefix);
    w.mln.gamma = Linear(n, d, d);
    Name(n, "%s.mln.beta", prefix);
    w.mln.beta = Linear(n, d, d);
    w.depth = depth;
    for (int i = 0; i < depth; ++i) {
      Name(n, "%s.inter_blocks.%d", prefix, i);
      w.blocks[i].block = Block(n, d, hidden);
      if (biased) {
        Name(n, "%s.inter_blocks.%d.id_bias_logit", prefix, i);
        w.blocks[i].id_bias_logit = Get(n, 1);
      }
    }
    return w;
  }

 private:
  const WeightBlob& blob_;
  Status status_ = Status::kOk;
};

// Visits every GEMM weight: f(weight, n, k, &packed) in one fixed order.
class WeightVisitor {
 public:
  virtual void Matrix(const float* weight, int n, int k, const float** packed) = 0;

  void Linear(ops::LinearWeights& l) { Matrix(l.weight, l.out, l.in, &l.packed); }
  void Attention(ops::MhaWeights& a, int d) {
    Matrix(a.in_proj_weight, 3 * d, d, &a.in_proj_packed);
    Matrix(a.out_proj_weight, d, d, &a.out_proj_packed);
  }
  void Block(TransformerBlockWeights& b, int d) {
    Attention(b.attn, d);
    Linear(b.mlp.fc1);
    Linear(b.mlp.fc2);
  }
  void Cross(CrossBlockWeights& b, int d) {
    Attention(b.attn, d);
    Linear(b.mlp.fc1);
    Linear(b.mlp.fc2);
  }
  void TwoLayer(TwoLayerWeights& t) {
    Linear(t.l0);
    Linear(t.l2);
  }
  void Interaction(InteractionWeights& w, int d) {
    Linear(w.mln.reduce);
    Linear(w.mln.gamma);
    Linear(w.mln.beta);
    for (int i = 0; i < w.depth; ++i) Block(w.blocks[i].block, d);
  }
  void All(SharpWeights& w) {
    const int d = w.h_proj.out;
    Linear(w.h_proj);
    for (int i = 0; i < w.encoder_depth; ++i) Block(w.h_embed[i], d);
    Linear(w.lane_embed.first0);
    Linear(w.lane_embed.first3);
    Linear(w.lane_embed.second0);
    Linear(w.lane_embed.second3);
    TwoLayer(w.pos_embed);
    for (int i = 0; i < w.encoder_depth; ++i) Block(w.blocks[i], d);
    for (int i = 0; i < w.decoder_depth; ++i) Cross(w.decoder.lane_blks[i], d);
    for (int i = 0; i < w.decoder_depth; ++i) Cross(w.decoder.target_blks[i], d);
    TwoLayer(w.decoder.pi);
    TwoLayer(w.decoder.loc);
    TwoLayer(w.dense_predictor);
    Interaction(w.scene_interact, d);
    Interaction(w.traj_interact, d);
    for (ops::LinearWeights& l : w.stream_loc) Linear(l);
    TwoLayer(w.traj_embed);
    TwoLayer(w.target_pos_embed);
    TwoLayer(w.target_center_embed);
    for (int i = 0; i < w.target_depth; ++i) Block(w.target_blocks[i], d);
  }
  void All(ConsistencyWeights& w) {
    const int d = w.pos_embed.l2.out;
    TwoLayer(w.pos_embed);
    for (TransformerBlockWeights& b : w.blocks1) Block(b, d);
    for (TransformerBlockWeights& b : w.blocks2) Block(b, d);
    for (ops::LinearWeights& l : w.loc) Linear(l);
    for (ops::LinearWeights& l : w.pi) Linear(l);
  }

 protected:
  ~WeightVisitor() = default;
};

// NOLINTNEXTLINE(cppcoreguidelines-virtual-class-destructor): final; never deleted through a base
class Packer final : public WeightVisitor {
 public:
  Packer(float* storage, size_t capacity) : storage_(storage), capacity_(capacity) {}
  void Matrix(const float* weight, int n, int k, const float** packed) override {
    const size_t need = ops::PackedWeightFloats(n, k);
    if (weight == nullptr || need > capacity_ - used_) __builtin_trap();  // GCOVR_EXCL_BR_LINE capacity-trap
    float* p = storage_ + used_;
    ops::PackWeights(n, k, weight, k, p);
    *packed = p;
    used_ += need;
  }
  size_t used() const { return used_; }

 private:
  float* storage_;
  size_t capacity_;
  size_t used_ = 0;
};

// Points each matrix at its panels in the companion file, found by the name
// of the blob tensor the weight was resolved from.
// NOLINTNEXTLINE(cppcoreguidelines-virtual-class-destructor): final; never deleted through a base
class Attacher final : public WeightVisitor {
 public:
  Attacher(const WeightBlob& blob, const PackedWeights& pack) : blob_(blob), pack_(pack) {}
  void Matrix(const float* weight, int n, int k, const float** packed) override {
    const char* name = nullptr;
    for (size_t i = 0; i < blob::kTensorCount && name == nullptr; ++i) {
      if (weight != nullptr && blob_.tensor(static_cast<blob::TensorId>(i)) == weight) name = blob::kTensorTable[i].name;
    }
    const float* p = pack_.Find(name, n, k);
    if (p == nullptr) status_ = Status::kPackTensorMissing;
    *packed = p;
  }
  Status status() const { return status_; }

 private:
  const WeightBlob& blob_;
  const PackedWeights& pack_;
  Status status_ = Status::kOk;
};

}  // namespace

Status CheckPanelSource(const WeightBlob& blob, const WeightPanels& panels) {
  const bool other = panels.companion != nullptr || panels.buffer != nullptr || panels.buffer_floats != 0;
  return blob.panel_form() && other ? Status::kBlobPanelForm : Status::kOk;
}

namespace {

template <class W>
Status Attach(const WeightBlob& blob, const PackedWeights& pack, W* w) {
  if (w == nullptr || !blob.loaded() || !pack.loaded()) return Status::kInvalidArgument;
  W copy = *w;
  Attacher a(blob, pack);
  a.All(copy);
  if (a.status() != Status::kOk) return a.status();
  *w = copy;
  return Status::kOk;
}

}  // namespace

size_t PackSharpWeights(SharpWeights* w, float* storage, size_t capacity) {
  Packer p(storage, capacity);
  p.All(*w);
  return p.used();
}

size_t PackConsistencyWeights(ConsistencyWeights* w, float* storage, size_t capacity) {
  Packer p(storage, capacity);
  p.All(*w);
  return p.used();
}

Status AttachPackedSharpWeights(const WeightBlob& blob, const PackedWeights& pack, SharpWeights* w) {
  return Attach(blob, pack, w);
}

Status AttachPackedConsistencyWeights(const WeightBlob& blob, const PackedWeights& pack, ConsistencyWeights* w) {
  return Attach(blob, pack, w);
}

Status ResolveSharpWeights(const WeightBlob& blob, const WeightDims& dims, SharpWeights* out) {
  if (out == nullptr || !blob.loaded()) return Status::kInvalidArgument;
  if (dims.encoder_depth < 1 || dims.encoder_depth > blob::kArchEncoderDepth || dims.decoder_depth < 1 ||
      dims.decoder_depth > blob::kArchDecoderDepth || dims.target_depth < 1 ||
      dims.target_depth > blob::kArchTargetDepth || dims.interaction_depth < 1 ||
      dims.interaction_depth > blob::kArchInteractionDepth) {
    return Status::kInvalidArgument;
  }
  const int d = dims.embed_dim, f = dims.mlp_hidden, k = dims.num_modes, tf = dims.future_steps;
  Resolver r(blob);
  SharpWeights w;
  w.encoder_depth = dims.encoder_depth;
  w.decoder_depth = dims.decoder_depth;
  w.target_depth = dims.target_depth;
  char n[blob::kTensorNameCapacity + 1];
  w.actor_type_embed = r.Get("actor_type_embed", static_cast<uint64_t>(dims.actor_types) * static_cast<uint64_t>(d));
  w.lane_type_embed = r.Get("lane_type_embed", static_cast<uint64_t>(d));
  w.h_proj = r.Linear("h_proj", d, dims.hist_features);
  for (int i = 0; i < dims.encoder_depth; ++i) {
    r.Name(n, "h_embed.%d", i);
    w.h_embed[i] = r.Block(n, d, f);
  }
  w.lane_embed.first0 = r.Linear("lane_embed.first_conv.0", 128, 3);
  w.lane_embed.first3 = r.Linear("lane_embed.first_conv.3", 256, 128);
  w.lane_embed.second0 = r.Linear("lane_embed.second_conv.0", 256, 512);
  w.lane_embed.second3 = r.Linear("lane_embed.second_conv.3", d, 256);
  w.pos_embed = r.TwoLayer("pos_embed", 4, d, d);
  for (int i = 0; i < dims.encoder_depth; ++i) {
    r.Name(n, "blocks.%d", i);
    w.blocks[i] = r.Block(n, d, f);
  }
  w.norm = r.Norm("norm", d);
  for (int i = 0; i < dims.decoder_depth; ++i) {
    r.Name(n, "decoder.lane_blks.%d", i);
    w.decoder.lane_blks[i] = r.CrossBlock(n, d, f);
    r.Name(n, "decoder.target_blks.%d", i);
    w.decoder.target_blks[i] = r.CrossBlock(n, d, f);
  }
  w.decoder.pi = r.TwoLayer("decoder.pi", d, 2 * d, 1);
  w.decoder.loc = r.TwoLayer("decoder.loc", d, 2 * d, 2 * tf);
  w.decoder.mode_embed = r.Get("decoder.mode_embed.weight", static_cast<uint64_t>(k) * static_cast<uint64_t>(d));
  w.dense_predictor = r.TwoLayer("dense_predictor", d, 256, 2 * tf);
  w.scene_interact = r.Interaction("scene_interact", d, f, dims.pose_features, dims.biased_interaction,
                                    dims.interaction_depth);
  w.traj_interact = r.Interaction("traj_interact", d, f, dims.pose_features, false, dims.interaction_depth);
  w.stream_loc[0] = r.Linear("stream_loc.0", 256, d);
  w.stream_loc[1] = r.Linear("stream_loc.2", d, 256);
  w.stream_loc[2] = r.Linear("stream_loc.4", 2 * tf, d);
  w.traj_embed = r.TwoLayer("traj_embed", 2 * tf, d, d);
  w.target_pos_embed = r.TwoLayer("target_pos_embed", 4, d, d);
  w.target_center_embed = r.TwoLayer("target_center_embed", 2, d, d);
  for (int i = 0; i < dims.target_depth; ++i) {
    r.Name(n, "target_blocks.%d", i);
    w.target_blocks[i] = r.Block(n, d, f);
  }
  w.target_norm = r.Norm("target_norm", d);
  if (r.status() != Status::kOk) return r.status();
  *out = w;
  return Status::kOk;
}

namespace {
constexpr const char kNewModeEmbed[] = "decoder.new_mode_embed.weight";
}  // namespace

bool HasMultiAgentTensors(const WeightBlob& blob) {
  if (!blob.loaded()) return false;
  for (size_t i = 0; i < blob::kTensorCount; ++i) {
    if (std::strcmp(blob::kTensorTable[i].name, kNewModeEmbed) == 0) {
      return blob.tensor(static_cast<blob::TensorId>(i)) != nullptr;
    }
  }
  return false;
}

Status ResolveMultiAgentWeights(const WeightBlob& blob, const WeightDims& dims, MultiAgentWeights* out) {
  if (out == nullptr || !blob.loaded()) return Status::kInvalidArgument;
  const int d = dims.embed_dim, f = dims.mlp_hidden, k = dims.num_modes, tf = dims.future_steps;
  Resolver r(blob);
  MultiAgentWeights w;
  char n[blob::kTensorNameCapacity + 1];
  w.new_mode_embed = r.Get(kNewModeEmbed, static_cast<uint64_t>(k) * static_cast<uint64_t>(d));
  ConsistencyWeights& c = w.consistency;
  c.actor_type_embed = r.Get("consitency_module.actor_type_embed", 3ull * static_cast<unsigned long long>(d));
  c.pos_embed = r.TwoLayer("consitency_module.pos_embed", 4, d, d);
  for (int i = 0; i < kConsistencyDepth; ++i) {
    r.Name(n, "consitency_module.blocks1.%d", i);
    c.blocks1[i] = r.Block(n, d, f);
    r.Name(n, "consitency_module.blocks2.%d", i);
    c.blocks2[i] = r.Block(n, d, f);
  }
  c.norm = r.Norm("consitency_module.norm", d);
  const int loc_out[3] = {256, d, 2 * tf}, pi_out[3] = {256, d, 1}, in[3] = {d, 256, d};
  for (int i = 0; i < 3; ++i) {
    r.Name(n, "consitency_module.loc.%d", 2 * i);
    c.loc[i] = r.Linear(n, loc_out[i], in[i]);
    r.Name(n, "consitency_module.pi.%d", 2 * i);
    c.pi[i] = r.Linear(n, pi_out[i], in[i]);
  }
  if (r.status() != Status::kOk) return r.status();
  *out = w;
  return Status::kOk;
}

}  // namespace sharp::model
