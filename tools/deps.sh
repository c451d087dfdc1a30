#!/usr/bin/env bash
# Install the Debian packages qtrack needs, only those that are missing.
# usage: tools/deps.sh [build|test|demo|bench|fuzz|boards|all]   (default: all)
set -euo pipefail

base=(cmake make gcc libc6-dev pkg-config libcairo2-dev libhidapi-dev libwebsockets-dev libcjson-dev libjs-three)
test_pkgs=(python3 python3-numpy python3-scipy gcc-arm-none-eabi libnewlib-arm-none-eabi valgrind qemu-system-arm libgpiod-dev
           qemu-system-x86  # tests/kernel: Debian's kernels in a guest
           chromium python3-websocket)  # qtrack view: the page in a real browser, driven over DevTools
bench_pkgs=(valgrind gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm chromium python3-websocket)
board_pkgs=(cmake make gcc libc6-dev pkg-config gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm libgpiod-dev libhidapi-dev libcairo2-dev
            libwebsockets-dev libcjson-dev)
fuzz_pkgs=(clang libclang-rt-14-dev)

case "${1:-all}" in
  build|demo) want=("${base[@]}") ;;
  test)       want=("${base[@]}" "${test_pkgs[@]}") ;;
  bench)      want=("${base[@]}" "${test_pkgs[@]}" "${bench_pkgs[@]}") ;;
  fuzz)       want=("${base[@]}" "${fuzz_pkgs[@]}") ;;
  boards)     want=("${board_pkgs[@]}") ;;
  all)        want=("${base[@]}" "${test_pkgs[@]}" "${bench_pkgs[@]}") ;;
  -h|--help)  sed -n '2,3p' "$0" | sed 's/^# //'; exit 0 ;;
  *) echo "tools/deps.sh: unknown set '$1' (build|test|demo|bench|fuzz|boards|all)" >&2; exit 2 ;;
esac

missing=()
for p in $(printf '%s\n' "${want[@]}" | sort -u); do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "qtrack: installing missing Debian packages: ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    SUDO=sudo
  else
    echo "qtrack: these packages are missing and I am not root: ${missing[*]}" >&2
    echo "qtrack: run as root, or: sudo apt-get install ${missing[*]}" >&2
    exit 1
  fi
else
  SUDO=
fi
export DEBIAN_FRONTEND=noninteractive
# A fresh machine has empty package lists; refresh them once if the install cannot find a package.
if ! $SUDO apt-get install -y --no-install-recommends "${missing[@]}"; then
  $SUDO apt-get update
  $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
fi
