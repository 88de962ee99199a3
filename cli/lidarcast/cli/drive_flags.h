// The flags that say how to read a recorded drive: which ROS bag topics hold the clouds and the
// poses, and the poses' frame (see lidarcast/drive/recorded_drive.h).
#pragma once

#include "lidarcast/drive/recorded_drive.h"

namespace lidarcast::tools {

DriveOptions DriveOptionsFromFlags();
// What --help says about the inputs the drive flags describe.
const char* DriveInputsHelp();

}  // namespace lidarcast::tools
