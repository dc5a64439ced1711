# skylane: the README's two commands.
#   make run   install missing Debian packages, configure and build build/, run the default scenario
#   make test  the same set-up, then the whole test suite (ctest)
# Both are safe to repeat: the set-up is a quick no-op when nothing changed.

BUILD_DIR   ?= build
BUILD_TYPE  ?= RelWithDebInfo
JOBS        ?= $(shell nproc)
# ccache hits across clones (CI builds a fresh clone in another folder).
export CCACHE_BASEDIR := $(CURDIR)
# Debug info holds the build folder; do not hash it, so clones share the cache.
export CCACHE_NOHASHDIR := 1
SCENARIO    ?= scenarios/default.yaml
DEBIAN_PACKAGES := cmake g++ make ninja-build ccache pkg-config \
  libbullet-dev libeigen3-dev cyclonedds-dev cyclonedds-tools liboctomap-dev libfcl-dev \
  libspdlog-dev libgtest-dev libgmock-dev libgeographiclib-dev libyaml-cpp-dev \
  nlohmann-json3-dev libcli11-dev libbenchmark-dev

.PHONY: all deps configure build run test bench clean

all: build

# Installs only what dpkg does not already have (as root, or through sudo when available).
deps:
	@missing=""; for p in $(DEBIAN_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "skylane: installing Debian packages:$$missing"; \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -q && \
	  $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $$missing; \
	fi

$(BUILD_DIR)/build.ninja: CMakeLists.txt | deps
	cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=$(BUILD_TYPE)

configure: deps $(BUILD_DIR)/build.ninja

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

run: build
	$(BUILD_DIR)/skylane run $(SCENARIO)

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

bench: build
	@for b in $(BUILD_DIR)/bench/bench_*; do echo "== $$b"; $$b; done

clean:
	rm -rf $(BUILD_DIR)
