// Content digest of files: FNV-1a 64 over their bytes, in order, as
// "fnv1a64:<16 hex digits>" (checkpoints, catalogs, manifests).
#pragma once
#include <string>
#include <vector>

namespace terraseg {

// Throws terraseg::Error naming a file that cannot be read.
std::string digest_files(const std::vector<std::string>& paths);

}  // namespace terraseg
