// The outputs of one command checked against each other before any work: two flags naming one
// file would have the later output silently replace the earlier one.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace rtb {

// Throws rtb::Error when two of the outputs ((flag, path); empty paths skipped) are one file: the
// same path once symlinks are resolved, or a hard link (st_dev, st_ino) of it. Existing devices and
// FIFOs are exempt (written directly; --out /dev/null --stats /dev/null loses nothing).
void checkDistinctOutputs(const std::vector<std::pair<std::string, std::string>>& outputs);

}  // namespace rtb
