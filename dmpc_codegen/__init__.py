"""dmpc-codegen: distributed MPC for landing a UAV on a USV, with generated embedded solvers.

Implements Bereza, Persson, Wahlberg (IFAC 2020), "Distributed Model Predictive Control for
Cooperative Landing".
"""

__version__ = "0.1.0"
