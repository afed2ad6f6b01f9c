// `vcanoid vcan`: kernel vcan interfaces (tools/vcan.h). Declared for its test.
#pragma once

namespace vcanoid::cli {

int cmd_vcan(int argc, char** argv);

}  // namespace vcanoid::cli
