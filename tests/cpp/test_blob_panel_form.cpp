// The single-file panel form of the blob (docs/blob_format.md, "The panel
// form") through LoadWeightBlob and InspectWeightBlob: a valid one loads and
// hands out its panels, and every check of the loader refuses a broken one
// with its status, as test_blob_loader.cpp does for the plain form; the other
// layout (panel entries in a plain blob, plain entries in the panel form,
// another panel width, a magic that does not match the header) is named too.
// Blobs are built by support/blob_builder (an independent writer).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "sharp/blob/blob_loader.h"
#include "sharp/blob/layout.generated.h"
#include "sharp/model_config.h"
#include "sharp/status.h"
#include "support/alloc_counter.h"
#include "support/blob_builder.h"

namespace {

using sharp::ModelConfig;
using sharp::Status;
using sharp::StatusName;
using sharp::WeightBlob;
using sharp::blob::kTensorCount;
using sharp::blob::kTensorTable;
using sharp::blob::TensorId;
using sharp::testing::AlignedBuffer;
using sharp::testing::BlobSpec;
using sharp::testing::GetU32;
using sharp::testing::GetU64;
using sharp::testing::PutU32;
using sharp::testing::PutU64;
using sharp::testing::Reseal;
using sharp::testing::Serialize;
namespace bo = sharp::testing::blob_offsets;

// The smallest configuration the generated table allows (test_blob_loader.cpp's).
constexpr ModelConfig kTinyConfig = {"tiny", 8, 2, 16, 2, 2, 10, 3, 5, 6, 20, 4, 3, 2, 2, 1, 1, 0, 0.1, 150.0};

std::string Name(Status s) { return StatusName(s); }
#define EXPECT_STATUS(expr, status) EXPECT_EQ(Name(expr), Name(status))
#define ASSERT_STATUS(expr, status) ASSERT_EQ(Name(expr), Name(status))

const BlobSpec& PanelSpec() {
  static const BlobSpec spec = sharp::testing::MakeValidPanelSpec(kTinyConfig, 5);
  return spec;
}
const AlignedBuffer& PanelBlob() {
  static const AlignedBuffer blob = Serialize(PanelSpec());
  return blob;
}

// Every load here also checks that nothing was allocated and a failure left `out` empty.
Status Load(const AlignedBuffer& b, const ModelConfig& config = kTinyConfig, size_t size = 0) {
  WeightBlob w;
  sharp::testing::AllocationCounter counter;
  const Status s = sharp::LoadWeightBlob(b.data(), size != 0 ? size : b.size(), config, &w);
  EXPECT_EQ(counter.count(), 0u);
  if (s != Status::kOk) EXPECT_FALSE(w.loaded());
  return s;
}
Status Load(const BlobSpec& spec, const ModelConfig& config = kTinyConfig) { return Load(Serialize(spec), config); }

int Entry(const BlobSpec& spec, const char* name) {
  const int i = spec.FindTensor(name);
  EXPECT_GE(i, 0) << name;
  return i;
}

// A GEMM weight whose rows fill whole panels (256 x 128 x 1): its panels are
// as large as its floats, so a changed dtype or shape passes the size check.
constexpr const char kWholePanels[] = "lane_embed.first_conv.3.weight";

TEST(BlobPanelForm, LoadsAndHandsOutPanelsForTheGemmWeightsOnly) {
  WeightBlob w;
  ASSERT_STATUS(sharp::LoadWeightBlob(PanelBlob().data(), PanelBlob().size(), kTinyConfig, &w), Status::kOk);
  EXPECT_TRUE(w.panel_form());
  EXPECT_EQ(w.header().panel, sharp::blob::kPanelWidth);
  EXPECT_EQ(w.header().layout_hash, sharp::testing::LayoutHash(kTinyConfig, sharp::blob::kPanelWidth));
  size_t gemm = 0;
  for (size_t i = 0; i < kTensorCount; ++i) {
    const TensorId id = static_cast<TensorId>(i);
    if (!sharp::testing::TensorEnabled(i, kTinyConfig)) continue;
    SCOPED_TRACE(kTensorTable[i].name);
    const auto& t = PanelSpec().tensors[Entry(PanelSpec(), kTensorTable[i].name)];
    const float* stored = kTensorTable[i].gemm ? w.panels(id) : w.tensor(id);
    ASSERT_NE(stored, nullptr);
    EXPECT_EQ(kTensorTable[i].gemm ? w.tensor(id) : w.panels(id), nullptr);
    EXPECT_EQ(reinterpret_cast<uintptr_t>(stored) % 64, 0u);
    EXPECT_EQ(std::memcmp(stored, t.values.data(), 4 * t.values.size()), 0);
    uint64_t numel = 1;
    for (uint32_t d = 0; d < t.ndim; ++d) numel *= t.dims[d];
    EXPECT_EQ(w.numel(id), numel);  // the logical shape, not the panels' size
    gemm += kTensorTable[i].gemm ? 1 : 0;
  }
  EXPECT_GT(gemm, 100u);
}

TEST(BlobPanelForm, InspectReadsEitherForm) {
  sharp::BlobView v;
  ASSERT_STATUS(sharp::InspectWeightBlob(PanelBlob().data(), PanelBlob().size(), &v), Status::kOk);
  EXPECT_EQ(v.header().panel, sharp::blob::kPanelWidth);
  for (uint32_t i = 0; i < v.header().tensor_count; ++i) {
    sharp::BlobTensorEntryInfo e;
    EXPECT_STATUS(v.TensorEntry(i, &e), Status::kOk) << i;
  }
  const AlignedBuffer plain = sharp::testing::BuildValidBlob(kTinyConfig, 5);
  ASSERT_STATUS(sharp::InspectWeightBlob(plain.data(), plain.size(), &v), Status::kOk);
  EXPECT_EQ(v.header().panel, 0u);
}

TEST(BlobPanelFormStatus, ContainerChecks) {
  const AlignedBuffer& good = PanelBlob();
  EXPECT_STATUS(Load(good.Realigned(1)), Status::kBlobMisaligned);
  EXPECT_STATUS(Load(good, kTinyConfig, 100), Status::kBlobTruncated);
  EXPECT_STATUS(Load(good, kTinyConfig, good.size() - 1), Status::kBlobTruncated);
  {
    AlignedBuffer b = good;
    b[6] = 'X';  // neither SHARPWB nor SHARPWP
    EXPECT_STATUS(Load(b), Status::kBlobBadMagic);
  }
  {
    AlignedBuffer b = good;
    PutU32(&b, bo::kEndianMarker, 0x0D0C0B0Au);
    EXPECT_STATUS(Load(b), Status::kBlobWrongEndianness);
  }
  {
    AlignedBuffer b = good;
    PutU32(&b, bo::kVersion, 2);
    EXPECT_STATUS(Load(b), Status::kBlobUnsupportedVersion);
  }
  {
    AlignedBuffer b = good;
    b.Resize(b.size() + 1);
    EXPECT_STATUS(Load(b), Status::kBlobTrailingBytes);
  }
  {
    AlignedBuffer b = good;
    b[GetU64(b, bo::kDataOffset) + 77] ^= 0x04;
    EXPECT_STATUS(Load(b), Status::kBlobCrcMismatch);
  }
}

// The panel width sits in the first reserved bytes; the magic says which form.
TEST(BlobPanelFormStatus, HeaderOfEitherForm) {
  const AlignedBuffer& good = PanelBlob();
  {
    AlignedBuffer b = good;
    PutU32(&b, bo::kReserved, 0);  // the panel form without a width
    Reseal(&b);
    EXPECT_STATUS(Load(b), Status::kBlobBadHeader);
  }
  {
    AlignedBuffer b = good;
    b[bo::kReserved + 4] = 1;  // the rest stays reserved
    Reseal(&b);
    EXPECT_STATUS(Load(b), Status::kBlobBadHeader);
  }
  {
    AlignedBuffer b = good;
    b[6] = 'B';  // the plain magic on a header that carries a panel width
    Reseal(&b);
    EXPECT_STATUS(Load(b), Status::kBlobBadHeader);
  }
  {
    AlignedBuffer b = good;
    PutU64(&b, bo::kDataSize, GetU64(b, bo::kDataSize) + 64);
    Reseal(&b);
    EXPECT_STATUS(Load(b), Status::kBlobBadHeader);
  }
}

// Another width is kPackPanelMismatch (after the CRC: the file is intact, its
// panels are not this build's), whatever the file's own consistency.
TEST(BlobPanelFormStatus, AnotherPanelWidth) {
  for (uint32_t width : {32u, 128u, 16u}) {
    SCOPED_TRACE(width);
    EXPECT_STATUS(Load(sharp::testing::MakeValidPanelSpec(kTinyConfig, 5, width)), Status::kPackPanelMismatch);
  }
  AlignedBuffer b = PanelBlob();
  PutU32(&b, bo::kReserved, 32);  // only the field changed: still refused by width
  Reseal(&b);
  EXPECT_STATUS(Load(b), Status::kPackPanelMismatch);
  b[bo::kDataOffset] ^= 1;  // ... but damage is named first
  EXPECT_STATUS(Load(b), Status::kBlobBadHeader);
}

TEST(BlobPanelFormStatus, ConfigSizeAndVariant) {
  ModelConfig ma = kTinyConfig;
  ma.multi_agent = 1;
  EXPECT_STATUS(Load(PanelBlob(), ma), Status::kBlobVariantMismatch);
  EXPECT_STATUS(Load(PanelBlob(), sharp::kAv2ModelConfig), Status::kBlobSizeMismatch);
  ModelConfig other = kTinyConfig;
  other.radius = 100.0;
  EXPECT_STATUS(Load(PanelBlob(), other), Status::kBlobConfigMismatch);
}

TEST(BlobPanelFormStatus, TensorEntries) {
  {  // a GEMM weight's entry with its float count, not its panels'
    BlobSpec s = PanelSpec();
    auto& t = s.tensors[Entry(s, "h_proj.weight")];
    t.nbytes = uint64_t{4} * t.dims[0] * t.dims[1];
    EXPECT_STATUS(Load(s), Status::kBlobBadTensorEntry);
  }
  {  // panels of a vector
    BlobSpec s = PanelSpec();
    s.tensors[Entry(s, "h_proj.bias")].dtype = sharp::blob::kDtypeF32Panels;
    EXPECT_STATUS(Load(s), Status::kBlobBadTensorEntry);
  }
  const AlignedBuffer& good = PanelBlob();
  const size_t e1 = sharp::testing::TensorEntryOffset(good, 1);
  {
    AlignedBuffer b = good;
    PutU64(&b, e1 + bo::kTenOffset, GetU64(b, e1 + bo::kTenOffset) + 4);
    Reseal(&b);
    EXPECT_STATUS(Load(b), Status::kBlobMisalignedOffset);
  }
  {
    AlignedBuffer b = good;
    PutU64(&b, e1 + bo::kTenOffset, (GetU64(b, bo::kFileSize) + 63) / 64 * 64);  // aligned, past the end
    Reseal(&b);
    EXPECT_STATUS(Load(b), Status::kBlobOffsetOutOfBounds);
  }
  {
    AlignedBuffer b = good;
    PutU64(&b, e1 + bo::kTenOffset, GetU64(b, sharp::testing::TensorEntryOffset(b, 0) + bo::kTenOffset));
    Reseal(&b);
    EXPECT_STATUS(Load(b), Status::kBlobOffsetOverlap);
  }
}

TEST(BlobPanelFormStatus, NamesDtypesShapes) {
  {
    BlobSpec s = PanelSpec();
    s.tensors[Entry(s, "h_proj.bias")].name = "h_proj.extra";
    EXPECT_STATUS(Load(s), Status::kBlobUnexpectedTensor);
  }
  {
    BlobSpec s = PanelSpec();
    s.tensors[Entry(s, "h_proj.bias")].name = "h_proj.weight";
    EXPECT_STATUS(Load(s), Status::kBlobDuplicateTensor);
  }
  {  // a GEMM weight stored plain in the panel form
    BlobSpec s = PanelSpec();
    s.tensors[Entry(s, kWholePanels)].dtype = sharp::blob::kDtypeF32;
    EXPECT_STATUS(Load(s), Status::kBlobTensorDtypeMismatch);
  }
  {  // panel entries in a plain blob (its magic says plain)
    BlobSpec s = sharp::testing::MakeValidSpec(kTinyConfig, 5);
    s.tensors[Entry(s, kWholePanels)].dtype = sharp::blob::kDtypeF32Panels;
    EXPECT_STATUS(Load(s), Status::kBlobTensorDtypeMismatch);
  }
  {  // [128 x 256 x 1] panels have the size of [256 x 128 x 1] ones
    BlobSpec s = PanelSpec();
    auto& t = s.tensors[Entry(s, kWholePanels)];
    std::swap(t.dims[0], t.dims[1]);
    EXPECT_STATUS(Load(s), Status::kBlobTensorShapeMismatch);
  }
  {
    BlobSpec s = PanelSpec();
    s.tensors.erase(s.tensors.begin() + Entry(s, "h_proj.bias"));
    EXPECT_STATUS(Load(s), Status::kBlobTensorMissing);
  }
}

// The plain form's layout hash on a panel-form file (or the reverse): every
// entry matches, only the signature says which layout the writer meant.
TEST(BlobPanelFormStatus, LayoutHashOfTheOtherForm) {
  BlobSpec s = PanelSpec();
  s.layout_hash = sharp::testing::LayoutHash(kTinyConfig);
  EXPECT_STATUS(Load(s), Status::kBlobLayoutMismatch);
  BlobSpec plain = sharp::testing::MakeValidSpec(kTinyConfig, 5);
  plain.layout_hash = sharp::testing::LayoutHash(kTinyConfig, sharp::blob::kPanelWidth);
  EXPECT_STATUS(Load(plain), Status::kBlobLayoutMismatch);
}

}  // namespace
