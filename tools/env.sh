# Environment for every target, script and test of this workspace. Source it from the repo root.
# DDS stays on loopback and on a domain of its own, so nothing leaves this machine and parallel
# runs do not hear each other.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 90) + 10 ))}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
_pma_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export VIRTUAL_ENV="$_pma_root/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
# The wheels do not set AMENT_PREFIX_PATH: message packages are found through the venv prefix.
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
export MPLBACKEND=Agg
export PYTHONDONTWRITEBYTECODE=1
if [ -f "$_pma_root/install/setup.bash" ]; then
  # install/setup.bash fails under `set -u`.
  _pma_had_u=0; case $- in *u*) _pma_had_u=1; set +u ;; esac
  # shellcheck disable=SC1091
  . "$_pma_root/install/setup.bash"
  [ "$_pma_had_u" = 1 ] && set -u
fi
# The workspace's console scripts (pma-experiment, pma-plan, pma-launch, ...) live where `ros2 run`
# finds them: install/<pkg>/lib/<pkg>.
for _pma_bin in "$_pma_root"/install/*/lib/pma_*; do
  [ -d "$_pma_bin" ] && case ":$PATH:" in *":$_pma_bin:"*) ;; *) PATH="$PATH:$_pma_bin" ;; esac
done
export PATH
unset _pma_root _pma_had_u _pma_bin
