"""Standard-library-only runtime that runs exported GQ(lambda) weights on an e-puck.

Python >= 3.8, no numpy, nothing imported from `formation` (SPEC section 9, issue 5).
Modules: `weights` (file format), `calibration` (IR intensity <-> distance), `tiling`,
`estimator` (8 distances -> errors), `policy`, `gq` (sparse GQ(lambda)), `reward`, `agent`
(the `Runtime` control step), `serial_port` + `epuck` (serial client), `__main__` (control loop).
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
