# Shared part of the Debian cross toolchain files: compilers, target root
# and the qemu-user emulator for SHARP_CROSS_TRIPLE (set by the includer).
set(CMAKE_C_COMPILER ${SHARP_CROSS_TRIPLE}-gcc)
set(CMAKE_CXX_COMPILER ${SHARP_CROSS_TRIPLE}-g++)
# Libraries and headers of the target only (/usr/<triple>); programs from the host.
set(CMAKE_FIND_ROOT_PATH /usr/${SHARP_CROSS_TRIPLE})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
# Target binaries run under qemu-user where it is installed (-L: the target's
# dynamic loader and libraries).
if(SHARP_CROSS_TRIPLE MATCHES "^aarch64")
  set(_sharp_qemu qemu-aarch64)
else()
  set(_sharp_qemu qemu-arm)
endif()
find_program(SHARP_CROSS_QEMU ${_sharp_qemu})
if(SHARP_CROSS_QEMU)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${SHARP_CROSS_QEMU} -L /usr/${SHARP_CROSS_TRIPLE})
endif()
