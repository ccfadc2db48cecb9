# Run by scripts/setup (bash, with ROOT set; also fine sourced): installs the Khronos glTF validator (npm package gltf-validator) into
# tools/gltf-validator/node_modules for the Blender export test. Idempotent; needs the npm
# registry, nothing else. Installs Debian's nodejs and npm when npm is missing.
s3o_setup_gltf_validator() {
    local root dir sudo=""
    root="${ROOT:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
    dir="$root/tools/gltf-validator"
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    if ! command -v npm >/dev/null 2>&1 || ! command -v node >/dev/null 2>&1; then
        echo "setup: installing Debian's nodejs and npm for the glTF validator"
        $sudo apt-get install -y --no-install-recommends nodejs npm || {
            echo "setup: could not install nodejs and npm with apt-get." >&2
            return 1
        }
    fi
    # npm ci only when the install is missing or older than the lock file.
    if [ -f "$dir/node_modules/gltf-validator/package.json" ] &&
       [ "$dir/node_modules/.package-lock.json" -nt "$dir/package-lock.json" ]; then
        return 0
    fi
    echo "setup: installing the glTF validator into tools/gltf-validator/node_modules"
    (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error) || {
        echo "setup: npm could not install gltf-validator (is the npm registry reachable?)." >&2
        return 1
    }
}
s3o_setup_gltf_validator
