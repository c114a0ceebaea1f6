// The robust losses that the refinements (per-frame LM, bundle adjustment) offer; one enum for all.
#pragma once

namespace ptzmr {

enum class RobustLoss { kTrivial, kHuber, kCauchy };

}  // namespace ptzmr
