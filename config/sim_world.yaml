# The simulated world: the truth that the sim turntable and the sim cameras share (DESIGN.md §3).
# Defaults are the paper's rig (Xu et al. 2019), with k3 = -0.05 so the lens does not fold back.
# Units: metres, radians unless a key's name says otherwise (_deg, _arcsec, _mm).
seed: 1                          # random seed of encoder noise and image noise

turntable:
  non_orthogonality_arcsec: 20.0 # true rotation of the inner axis about Z (axis non-orthogonality)
  axis_offset_mm: 0.2            # true offset between the two axes along Z
  outer_scale: 0.0               # true relative encoder scale error, outer axis
  inner_scale: 0.0               # true relative encoder scale error, inner axis
  encoder_noise_arcsec: 1.0      # 1-sigma noise of each reported encoder angle
