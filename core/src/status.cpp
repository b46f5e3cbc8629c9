#include "sharp/status.h"

#include "status_table.h"

namespace sharp {

const char* StatusName(Status status) {
  switch (status) {
#define SHARP_STATUS_NAME(name, c_name, description) \
  case Status::name:                                 \
    return #name;
    SHARP_STATUS_TABLE(SHARP_STATUS_NAME)
#undef SHARP_STATUS_NAME
  }
  return "kUnknownStatus";
}

const char* StatusDescription(Status status) {
  switch (status) {
#define SHARP_STATUS_DESCRIPTION(name, c_name, description) \
  case Status::name:                                        \
    return description;
    SHARP_STATUS_TABLE(SHARP_STATUS_DESCRIPTION)
#undef SHARP_STATUS_DESCRIPTION
  }
  return "Not a status of this library: a corrupted value or one of another release.";
}

}  // namespace sharp
