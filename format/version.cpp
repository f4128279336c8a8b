#include "format/version.h"

#include "git_revision.h"

namespace octvol {
const char* octvolVersion() { return OCTVOL_VERSION; }
const char* octvolGitRevision() { return OCTVOL_GIT_REVISION; }
}  // namespace octvol
