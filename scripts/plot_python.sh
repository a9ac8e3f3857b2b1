# Sourced by the scripts that plot (reproduce.sh, reproduce_stability.sh, demo_sweep.sh).
# plot_python prints the interpreter for scripts/plot*.py: $PYTHON when set, else the first of
# python3 and /usr/bin/python3 that has matplotlib and numpy (a pyenv python3 first on PATH may lack
# them); nothing when there is none.
plot_python() {
  if [ -n "${PYTHON:-}" ]; then
    echo "$PYTHON"
    return
  fi
  local c
  for c in python3 /usr/bin/python3; do
    if command -v "$c" >/dev/null && "$c" -c "import matplotlib, numpy" 2>/dev/null; then
      echo "$c"
      return
    fi
  done
}
