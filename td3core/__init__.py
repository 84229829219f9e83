"""td3core: a compact TD3 (Fujimoto et al., 2018) with its ablations and DDPG, for MuJoCo Reacher-v5.

Importing the package is cheap (no torch): `td3core.config` holds the hyper-parameters and the
method presets; the modules that need torch import it themselves.
"""

__version__ = "0.1.0"
