# Thin wrapper over the CMake presets. Every target installs missing Debian packages
# first (tools/deps.sh), then configures, builds and runs.
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
CTEST_FLAGS ?= --output-on-failure -j $(JOBS)

.PHONY: all build demo test test-host test-asan cross boards bench fuzz install clean help

BOARDS ?= qemu-mps2-an386 qemu-microbit blackpill-f411 sbc

all: build

help:
	@echo "make          build the host tool (build/host/host/qtrack)"
	@echo "make demo     run the main job on the simulated default"
	@echo "make test     the whole suite: host, host-asan (ASan+UBSan), Cortex-M0/M4F core builds"
	@echo "make boards   the bare-metal images for QEMU (build/<board>/boards/<board>/*.elf)"
	@echo "make bench    print accuracy and cost figures (callgrind instruction counts)"
	@echo "make fuzz     libFuzzer on the report decoders, the model loader, the filters and the view's messages (clang)"
	@echo "make install  install qtrack to /usr/local/bin and the udev rule (root)"
	@echo "make clean    remove build/"

build:
	@tools/deps.sh build
	cmake --preset host
	cmake --build --preset host -j $(JOBS)

demo: build
	@mkdir -p build/demo
	build/host/host/qtrack demo -o build/demo/shoulder-log.csv

install: build
	cmake --install build/host
	@echo "udev rule installed: replug the board (or: udevadm control --reload && udevadm trigger)"

# The real-kernel tests need Debian's kernel packages (about 150 MB): their fetch starts in the
# background at once and runs while the rest builds (its fixtures wait for it under a lock).
test:
	@tools/deps.sh test
	@mkdir -p build && (/usr/bin/python3 tests/kernel/guest.py fetch build >build/kernel-fetch.log 2>&1 &)
	$(MAKE) --no-print-directory boards test-host test-asan cross

boards:
	@tools/deps.sh boards
	@for b in $(BOARDS); do cmake --preset $$b && cmake --build --preset $$b -j $(JOBS) || exit 1; done

test-host:
	cmake --preset host
	cmake --build --preset host -j $(JOBS)
	ctest --preset host $(CTEST_FLAGS)

# The host tests again under ASan/UBSan, but for two whose time goes to something the sanitizers
# do not look at (CMakePresets.json's host-asan test filter): host_link_qemu_microbit (90 s of an
# emulated Cortex-M0 behind a UART; the tool's link code is under ASan in host_link_sim and
# host_link_faults) and host_view_page (a minute of headless chromium; the view's parser and
# server run under ASan in host_view and fuzz_view). Both run in the host preset.
test-asan:
	cmake --preset host-asan
	cmake --build --preset host-asan -j $(JOBS)
	ctest --preset host-asan $(CTEST_FLAGS)

# The portable core for Cortex-M0 (fixed point, checked free of float and libm) and
# Cortex-M4F (hard float), with -Wall -Wextra -Werror.
cross:
	cmake --preset core-m0
	cmake --build --preset core-m0 -j $(JOBS)
	cmake --preset core-m4f
	cmake --build --preset core-m4f -j $(JOBS)

bench:
	@tools/deps.sh bench
	cmake --preset host
	cmake --build --preset host -j $(JOBS)
	$(MAKE) --no-print-directory cross boards
	/usr/bin/python3 tests/bench/bench.py --build build/host

# libFuzzer on the report decoders and the model loader, and on the filters with bad sensor
# values (clang), FUZZ_SECONDS each.
FUZZ_SECONDS ?= 60
fuzz:
	@tools/deps.sh fuzz
	cmake --preset fuzz
	cmake --build --preset fuzz -j $(JOBS) --target fuzz_proto fuzz_fusion fuzz_view
	mkdir -p build/fuzz/corpus build/fuzz/corpus-fusion build/fuzz/corpus-view
	build/fuzz/tests/fuzz/fuzz_proto -max_total_time=$(FUZZ_SECONDS) build/fuzz/corpus
	build/fuzz/tests/fuzz/fuzz_fusion -max_total_time=$(FUZZ_SECONDS) build/fuzz/corpus-fusion
	build/fuzz/tests/fuzz/fuzz_view -max_total_time=$(FUZZ_SECONDS) build/fuzz/corpus-view

clean:
	rm -rf build
