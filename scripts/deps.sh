# Sourced by scripts/demo and scripts/test: makes sure the Debian 12 packages the build needs
# are installed. As root it installs what is missing; otherwise it prints the exact command
# and stops.
POLYTILE_PACKAGES=(
  cmake ninja-build g++ pkg-config
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers vulkan-validationlayers-dev
  glslang-tools libglm-dev libtinygltf-dev libstb-dev libtinyobjloader-dev zlib1g-dev
  nlohmann-json3-dev libcli11-dev libgtest-dev libbenchmark-dev libboost-graph-dev
  libglfw3-dev libimgui-dev xvfb
)

polytile_install_deps() {
  local missing=()
  for package in "${POLYTILE_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" ||
      missing+=("$package")
  done
  ((${#missing[@]} == 0)) && return 0
  if [[ $(id -u) -ne 0 ]]; then
    echo "polytile needs these Debian packages; install them as root with:" >&2
    echo "  apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
  echo "Installing: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# Tests and scripts run on lavapipe (Mesa's CPU Vulkan) so results do not depend on the GPU.
export VK_DRIVER_FILES=${VK_DRIVER_FILES:-/usr/share/vulkan/icd.d/lvp_icd.x86_64.json}
