#pragma once

namespace ptzmr {

// The library's version, "MAJOR.MINOR.PATCH".
const char* VersionString();

}  // namespace ptzmr
