"""Samples OpenSim 4.6's Millard 2012 passive fibre force-length curve with the Rajagopal 2016
model's settings (strain 0 at zero force, 0.7 at one normalised force; the other parameters at
their defaults, as the model leaves them) and its tendon force-length curve (all defaults in the
model: strain 0.049 at F0), and prints the points that src/muscle/curves.rs interpolates
(MILLARD_PASSIVE_X / _Y, MILLARD_TENDON_X / _Y).

How to run (the opensim wheel from PyPI, version 4.6, in a throw-away venv, never committed):
    python3 -m venv target/osim-venv && target/osim-venv/bin/pip install opensim numpy
    target/osim-venv/bin/python scripts/millard-curves.py
"""

import opensim as osim

STRAIN_AT_ZERO = 0.0
STRAIN_AT_ONE = 0.7


def main():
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
