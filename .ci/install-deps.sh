#!/bin/bash
# Installs what building, testing and the demo need, from Debian's packages.
# Idempotent and quick when everything is there (no network then).
# python3-scipy and python3-matplotlib: codegen/sharp-wcet-report (docs/wcet.md).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/install-missing.sh"
install_missing cmake make g++ libgtest-dev libgmock-dev libbenchmark-dev \
                python3 python3-numpy python3-torch python3-scipy python3-matplotlib \
                libopenblas0-pthread parallel
