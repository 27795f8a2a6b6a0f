"""Units: SI everywhere inside, the paper's units (mm, Hz, periods) only at the edges
(command line, plots, descriptions). The one place for the conversion factor.

>>> 30 * MM                      # 30 mm in metres
0.03
>>> round(0.005 / MM, 12)        # 5 mm back in millimetres
5.0
"""

#: One millimetre [m]: multiply a length in mm by it for metres, divide metres by it for mm.
MM = 1e-3

__all__ = ["MM"]
