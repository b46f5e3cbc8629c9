// Status codes of every fallible call in sharp-embedded.
//
// Nothing in core/ throws or aborts on bad input: each call returns one of
// these (TfLiteStatus style, but specific enough that a log line names the
// defect). Values are stable: new codes are appended within their group.
#pragma once

#include <cstdint>

namespace sharp {

enum class Status : int32_t {
  kOk = 0,
  kInvalidArgument = 1,  // null pointer or impossible argument

  // Weight blob (see docs/blob_format.md for the order of the checks).
  kBlobMisaligned = 100,        // blob base address not 64-byte aligned
  kBlobTruncated = 101,         // fewer bytes than the header or file_size says
  kBlobBadMagic = 102,
  kBlobWrongEndianness = 103,   // written on a machine of the other byte order
  kBlobBadHeader = 104,         // inconsistent sizes, counts, offsets or hashes
  kBlobUnsupportedVersion = 105,
  kBlobCrcMismatch = 106,
  kBlobConfigMismatch = 107,    // blob is for another model configuration
  kBlobBadTensorEntry = 108,    // malformed tensor-table entry
  kBlobMisalignedOffset = 109,  // tensor data not 64-byte aligned
  kBlobOffsetOutOfBounds = 110,
  kBlobOffsetOverlap = 111,
  kBlobUnexpectedTensor = 112,  // tensor the compiled model does not have
  kBlobDuplicateTensor = 113,
  kBlobTensorDtypeMismatch = 114,
  kBlobTensorShapeMismatch = 115,
  kBlobTensorMissing = 116,
  kBlobLayoutMismatch = 117,    // layout hash differs although every entry matched
};

// Stable, human-readable name ("kBlobCrcMismatch"); never null.
const char* StatusName(Status status);

inline bool Ok(Status s) { return s == Status::kOk; }

}  // namespace sharp
