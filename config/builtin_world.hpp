#pragma once
// The seed paper's tray (worlds/paper-tray.json), built into the binaries so that the demo and
// the tools need no data files.

#include "config/world.hpp"

namespace coverd::config {

World paper_tray();

}  // namespace coverd::config
