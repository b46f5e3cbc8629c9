#include "sharp/status.h"

namespace sharp {

const char* StatusName(Status status) {
  switch (status) {
#define SHARP_STATUS_CASE(name) \
  case Status::name:            \
    return #name;
    SHARP_STATUS_CASE(kOk)
    SHARP_STATUS_CASE(kInvalidArgument)
    SHARP_STATUS_CASE(kBlobMisaligned)
    SHARP_STATUS_CASE(kBlobTruncated)
    SHARP_STATUS_CASE(kBlobBadMagic)
    SHARP_STATUS_CASE(kBlobWrongEndianness)
    SHARP_STATUS_CASE(kBlobBadHeader)
    SHARP_STATUS_CASE(kBlobUnsupportedVersion)
    SHARP_STATUS_CASE(kBlobCrcMismatch)
    SHARP_STATUS_CASE(kBlobConfigMismatch)
    SHARP_STATUS_CASE(kBlobBadTensorEntry)
    SHARP_STATUS_CASE(kBlobMisalignedOffset)
    SHARP_STATUS_CASE(kBlobOffsetOutOfBounds)
    SHARP_STATUS_CASE(kBlobOffsetOverlap)
    SHARP_STATUS_CASE(kBlobUnexpectedTensor)
    SHARP_STATUS_CASE(kBlobDuplicateTensor)
    SHARP_STATUS_CASE(kBlobTensorDtypeMismatch)
    SHARP_STATUS_CASE(kBlobTensorShapeMismatch)
    SHARP_STATUS_CASE(kBlobTensorMissing)
    SHARP_STATUS_CASE(kBlobLayoutMismatch)
#undef SHARP_STATUS_CASE
  }
  return "kUnknownStatus";
}

}  // namespace sharp
