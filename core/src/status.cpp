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
    SHARP_STATUS_CASE(kBlobVariantMismatch)
    SHARP_STATUS_CASE(kBlobTrailingBytes)
    SHARP_STATUS_CASE(kStepNotInitialized)
    SHARP_STATUS_CASE(kStepBadStream)
    SHARP_STATUS_CASE(kStepBadAgentCount)
    SHARP_STATUS_CASE(kStepBadLaneCount)
    SHARP_STATUS_CASE(kStepFocalAgentInvalid)
    SHARP_STATUS_CASE(kStepNoValidLane)
    SHARP_STATUS_CASE(kStepAgentWithoutValidStep)
    SHARP_STATUS_CASE(kStepBadAgentType)
    SHARP_STATUS_CASE(kStepNonFiniteInput)
    SHARP_STATUS_CASE(kStepTimestampNotIncreasing)
    SHARP_STATUS_CASE(kStepTimestampGapTooLarge)
    SHARP_STATUS_CASE(kStepBadRowCount)
    SHARP_STATUS_CASE(kStepNonFiniteOutput)
    SHARP_STATUS_CASE(kSceneTooManyTracks)
    SHARP_STATUS_CASE(kSceneTooManyLanes)
    SHARP_STATUS_CASE(kSceneTooManyTargets)
    SHARP_STATUS_CASE(kSceneNonFinite)
    SHARP_STATUS_CASE(kSceneBadObjectType)
    SHARP_STATUS_CASE(kSceneDuplicateTrackId)
    SHARP_STATUS_CASE(kSceneDegenerateLane)
    SHARP_STATUS_CASE(kSceneNoLanes)
    SHARP_STATUS_CASE(kSceneTargetNotFound)
    SHARP_STATUS_CASE(kSceneTargetNotObserved)
    SHARP_STATUS_CASE(kSceneHeadingOutOfRange)
    SHARP_STATUS_CASE(kSceneNotPrepared)
    SHARP_STATUS_CASE(kSceneTimeOutOfRange)
    SHARP_STATUS_CASE(kSceneBadTrack)
    SHARP_STATUS_CASE(kSceneLaneOutOfRange)
    SHARP_STATUS_CASE(kEngineDuplicateTargetId)
    SHARP_STATUS_CASE(kEngineSlotsFull)
    SHARP_STATUS_CASE(kEngineBadOptions)
    SHARP_STATUS_CASE(kEngineResultTooSmall)
    SHARP_STATUS_CASE(kEngineClockJump)
    SHARP_STATUS_CASE(kBuildConfigMismatch)
#undef SHARP_STATUS_CASE
  }
  return "kUnknownStatus";
}

}  // namespace sharp
