# Sourced, not run, by the .ci/install-*.sh scripts: `install_missing PKG...`
# installs from Debian's packages those of PKG that dpkg does not have yet.
# Says nothing and needs no network when none is missing (so every stage can
# call its install script first).
install_missing() {
  local missing=() p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  ((${#missing[@]})) || return 0
  echo "installing: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}
