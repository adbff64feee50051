// Checks every binary that writes runs on its paths before any work: an
// output must not be one of the inputs (inputs are never modified), and its
// folder must exist.
#pragma once

#include <string>
#include <vector>

namespace terraseg {

// True when a and b name the same file: the same inode (hard links,
// symlinks, ./x vs x) when both exist, else the same normalised absolute path.
bool same_file(const std::string& a, const std::string& b);

// For each non-empty output: Error(output, "is also an input ...") when it is
// the same file as a non-empty input (unless allow_in_place; `in_place_flag`,
// e.g. "--in-place", is named in the message when the binary offers one), and
// Error(output, "output folder does not exist: <folder>") when its folder is missing.
void check_outputs(const std::vector<std::string>& inputs, const std::vector<std::string>& outputs,
                   bool allow_in_place = false, const std::string& in_place_flag = "");

// Error(path, "output folder does not exist: <folder>") unless the folder
// `path` goes into exists ("" = the current folder, which does).
void require_output_folder(const std::string& path);

}  // namespace terraseg
