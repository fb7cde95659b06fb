"""Samples OpenSim 4.6's Millard 2012 passive fibre force-length curve with the Rajagopal 2016
model's settings (strain 0 at zero force, 0.7 at one normalised force; the other parameters at
their defaults, as the model leaves them) and its tendon force-length curve (all defaults in the
model: strain 0.049 at F0), and prints the points that src/muscle/curves.rs interpolates
(MILLARD_PASSIVE_X / _Y, MILLARD_TENDON_X / _Y). With `--active` it prints instead the active
force-length and force-velocity curves as every Rajagopal 2016 muscle sets them (active
force-length 0.25 / 0.77 / 1.9 l0, shallow ascending slope 0.75, minimum 0; force-velocity slopes
0 and 0.25 at and near v_max concentric, 5 isometric, 0 and 0.15 at and near v_max eccentric,
eccentric multiplier 1.4, curviness 0.6 / 0.9 as the defaults the model leaves), the points of
src/muscle/millard.rs.

How to run (the opensim wheel from PyPI, version 4.6, in a throw-away venv, never committed):
    python3 -m venv target/osim-venv && target/osim-venv/bin/pip install opensim numpy
    target/osim-venv/bin/python scripts/millard-curves.py
"""

import sys

import opensim as osim

STRAIN_AT_ZERO = 0.0
STRAIN_AT_ONE = 0.7


def active_curves():
    fl = osim.ActiveForceLengthCurve(0.25, 0.77, 1.9, 0.75, 0.0)
    fv = osim.ForceVelocityCurve(0.0, 0.25, 5.0, 0.0, 0.15, 1.4, 0.6, 0.9)
    print(f"// OpenSim {osim.GetVersionAndDate()}: ActiveForceLengthCurve(0.25, 0.77, 1.9, 0.75, 0),"
          " ForceVelocityCurve(0, 0.25, 5, 0, 0.15, 1.4, 0.6, 0.9)")
    xs = [0.25 + 0.01 * i for i in range(166)]
    vs = [-1.0 + 0.01 * i for i in range(201)]

    def rows(values):
        return "\n".join("    " + ", ".join(f"{v:.9f}" for v in values[i:i + 8]) + "," for i in range(0, len(values), 8))

    print(f"pub(super) const ACTIVE_START: f64 = 0.25;\npub(super) const ACTIVE_STEP: f64 = 0.01;")
    print(f"pub(super) const ACTIVE_Y: [f64; {len(xs)}] = [\n{rows([fl.calcValue(x) for x in xs])}\n];")
    print(f"pub(super) const VELOCITY_STEP: f64 = 0.01;")
    print(f"pub(super) const VELOCITY_Y: [f64; {len(vs)}] = [\n{rows([fv.calcValue(v) for v in vs])}\n];")
    print(f"// end slopes: active {fl.calcDerivative(xs[0], 1):.3g}, {fl.calcDerivative(xs[-1], 1):.3g};"
          f" velocity {fv.calcDerivative(-1.0, 1):.3g}, {fv.calcDerivative(1.0, 1):.3g}")


def main():
    if "--active" in sys.argv[1:]:
        active_curves()
        return
    c = osim.FiberForceLengthCurve(STRAIN_AT_ZERO, STRAIN_AT_ONE, 0.2, 2.0 / (STRAIN_AT_ONE - STRAIN_AT_ZERO), 0.75)
    xs = [1.0 + 0.025 * i for i in range(29)]
    print(f"// OpenSim {osim.GetVersionAndDate()}: FiberForceLengthCurve({STRAIN_AT_ZERO}, {STRAIN_AT_ONE}),"
          f" stiffness at low force {c.getStiffnessAtLowForceInUse()}, at F0 {c.getStiffnessAtOneNormForceInUse()},"
          f" curviness {c.getCurvinessInUse()}")
    print("const MILLARD_PASSIVE_X: [f64; %d] = [%s];" % (len(xs), ", ".join(f"{x:.3f}" for x in xs)))
    print("const MILLARD_PASSIVE_Y: [f64; %d] = [%s];" % (len(xs), ", ".join(f"{c.calcValue(x):.9f}" for x in xs)))
    print(f"// slope beyond {xs[-1]:.3f}: {c.calcDerivative(xs[-1], 1):.9f}")
    t = osim.TendonForceLengthCurve()
    print(f"// TendonForceLengthCurve: strain at F0 {t.getStrainAtOneNormForce()}, stiffness at F0"
          f" {t.getStiffnessAtOneNormForceInUse()}, force at toe end {t.getNormForceAtToeEndInUse()},"
          f" curviness {t.getCurvinessInUse()}")
    es = [0.0025 * i for i in range(17)]
    print("const MILLARD_TENDON_X: [f64; %d] = [%s];" % (len(es), ", ".join(f"{e:.4f}" for e in es)))
    print("const MILLARD_TENDON_Y: [f64; %d] = [%s];" % (len(es), ", ".join(f"{t.calcValue(1 + e):.9f}" for e in es)))
    print(f"// slope beyond strain {es[-1]:.4f}: {t.calcDerivative(1 + es[-1], 1):.9f}")


if __name__ == "__main__":
    main()
