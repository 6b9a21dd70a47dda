"""The exported folder cross-builds for ARM (aarch64, armhf) with ``make CC=... AR=...`` and its
check passes there under qemu's user-mode emulator.

Needs Debian's ``gcc-aarch64-linux-gnu``, ``gcc-arm-linux-gnueabihf`` and ``qemu-user`` (the test
skips and prints the install command without them; ``.ci/run`` installs them). Another target may
round differently (fused multiply-add): the measured difference is reported and held to
:data:`~scalf_casadi.codegen.export.CROSS_TOL`.
"""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from scalf_casadi.codegen.export import CROSS_TOL, parse_check_line

pytestmark = pytest.mark.slow
INSTALL = "apt-get install -y gcc-aarch64-linux-gnu gcc-arm-linux-gnueabihf qemu-user"
TARGETS = {  # name: (compiler prefix, emulator, its sysroot, ELF e_machine)
    "aarch64": ("aarch64-linux-gnu-", "qemu-aarch64", "/usr/aarch64-linux-gnu", 183),
    "armhf": ("arm-linux-gnueabihf-", "qemu-arm", "/usr/arm-linux-gnueabihf", 40),
}


@pytest.mark.parametrize("target", sorted(TARGETS))
def test_the_folder_builds_and_checks_on_arm_under_qemu(target, exported, tmp_path_factory):
    prefix, emu, sysroot, machine = TARGETS[target]
    missing = [t for t in (f"{prefix}gcc", f"{prefix}ar", emu) if shutil.which(t) is None]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed: {INSTALL}")
    if (exported.folder / "daqp").is_dir():
        pytest.skip("the generated C still includes DAQP's headers and links the casadi wheel's "
                    "x86_64-only libdaqpstat.a: no ARM build until the MPC's QP solver is "
                    "built from source")
    folder = tmp_path_factory.mktemp(f"cross-{target}") / "folder"
    shutil.copytree(exported.folder, folder)
    made = subprocess.run(["make", "-j2", "OPT=-O1", f"CC={prefix}gcc", f"AR={prefix}ar"],
                          cwd=folder, capture_output=True, text=True)
    assert made.returncode == 0, made.stderr[-3000:]
    head = (folder / "main").read_bytes()[:20]
    assert head[:4] == b"\x7fELF" and int.from_bytes(head[18:20], "little") == machine
    run = subprocess.run(["make", "-s", "check", f"EMU={emu} -L {sysroot}",
                          f"CHECK_TOL={CROSS_TOL!r}"], cwd=folder, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    ticks, constrained, worst = parse_check_line(run.stdout)
    sys.stderr.write(f"\n{target} under {emu}: {run.stdout.strip()}\n")
    assert ticks >= 2000 and constrained >= 1 and worst <= CROSS_TOL
