# astral defaults: copy this file, edit it, and pass it with `astral --config FILE ...`
# (or set ASTRAL_CONFIG=FILE; process-pool workers inherit it). Every key is optional;
# tests/test_config.py checks that this file equals the built-in defaults.
numeric:
  rtol: 1.0e-12          # tolerance of the numeric judge (heyoka: its one tolerance; DOP853: relative)
  atol: 1.0e-12          # absolute tolerance (DOP853 only)
  escape_radius: 1.0e+4  # r (r0 units) at which a trajectory counts as escaped
  integrator: heyoka     # the numeric judge: heyoka (Taylor, tolerance rtol) or scipy (DOP853)
validity:
  local_eps_max_first: 0.02    # trust first/linear while eps r^(2-alpha) <= this (error ~ (2-11) eps)
  local_eps_max_second: 0.05   # trust second while eps r^(2-alpha) <= this (error ~ (10-40) eps^2)
  local_eps_max_semi: 0.05     # trust semi (r and t) while eps r^(2-alpha) <= this (<= 4 % measured)
