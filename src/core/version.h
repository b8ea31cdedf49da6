#pragma once

namespace gp {

// The project version ("0.1.0") and the short git commit the binary was built from
// ("unknown" outside a git checkout, with "-dirty" when tracked files were modified).
// Defined in a file generated at build time (cmake/Version.cmake).
const char* version();
const char* git_commit();

}  // namespace gp
