"""A run compiles only what it needs: the compiled loop is specialised to the controller's kind, so a
first run of CNNSMC does not compile the baselines' laws (a first run's wait, docs/PERFORMANCE.md)."""

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow      # a first compilation, in a fresh kernel cache

PROBE = """
import json, nnsmc
from nnsmc.controllers import compiled
robot = nnsmc.builtin_robot("pelican")
result = nnsmc.simulate(robot, nnsmc.make_controller("cnnsmc", robot, 0), nnsmc.scenario("hold", robot=robot))
print(json.dumps({"status": result.meta["status"], **{name: len(law.signatures) for name, law in
                  (("nnsmc", compiled.nnsmc_law), ("pd", compiled.pd_law), ("ctc", compiled.ctc_law),
                   ("smc", compiled.smc_law), ("adaptive", compiled.adaptive_law), ("any", compiled.any_law))}}))
"""


def test_a_first_cnnsmc_run_compiles_its_own_law_and_no_other(tmp_path):
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=900,
                          env={**__import__("os").environ, "NNSMC_CACHE_DIR": str(tmp_path)})
    assert done.returncode == 0, done.stderr
    compiled = json.loads(done.stdout.splitlines()[-1])
    assert compiled == {"status": "completed", "nnsmc": 1, "pd": 0, "ctc": 0, "smc": 0, "adaptive": 0, "any": 0}
