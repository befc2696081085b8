"""``python -m rhex_mj``: the list of commands."""

COMMANDS = """rhex-mj commands (each takes --help):
  python -m rhex_mj.mission {ground,pond,wall}   run a mission headless (--video, --plot, --json, --log)
  python -m rhex_mj.flight OPTION                the thesis's free-air flight test of a propulsion option
  python -m rhex_mj.design table|export          propulsion x battery table, the selection; export a design as XML
  python -m rhex_mj.report                       renders/REPORT.md: our figures beside the thesis's
  python -m rhex_mj.sweep SWEEP.toml             parametric sweeps over designs and missions
  python -m rhex_mj.view [MISSION|XML]           live viewer that reloads the XML when you save it
  python -m rhex_mj.bench                        speed against MuJoCo's own stepping
  python -m rhex_mj.meshes                       regenerate the C-leg mesh"""

if __name__ == "__main__":
    print(COMMANDS)
