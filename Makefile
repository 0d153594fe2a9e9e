# The two commands of the README: `make demo` and `make test`. Both do all set-up first.
BUILD ?= build
ASAN_BUILD ?= build-asan
JOBS ?= $(shell nproc)
GV := $(BUILD)/graspvision

.PHONY: setup configure build demo test sanitize bench clean

setup:
	./scripts/setup.sh

configure: setup
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release

build: configure
	cmake --build $(BUILD) -j $(JOBS)

demo: build
	./scripts/demo.sh $(GV)

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) --timeout 600

# ASan + UBSan build; runs the tests labelled in SANITIZE_LABELS (regex over CTest labels).
SANITIZE_LABELS ?= .
sanitize: setup
	cmake -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DGV_SANITIZE=ON -DGV_BUILD_BENCH=OFF
	cmake --build $(ASAN_BUILD) -j $(JOBS)
	cd $(ASAN_BUILD) && ASAN_OPTIONS=detect_leaks=0 ctest --output-on-failure -j $(JOBS) -L '$(SANITIZE_LABELS)' --timeout 1200

clean:
	rm -rf $(BUILD) $(ASAN_BUILD)
