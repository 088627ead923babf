# Scenes that once broke one of the headline guarantees, kept as formations_add_scenario_test
# cases (label `scene`): formation_check fails with exit 4 when a follower's controls leave its
# limits and, with NO_CONTACTS, exit 3 when two bodies overlap.
set(_guarantee_scenes "${CMAKE_CURRENT_LIST_DIR}")
# A short, wide vehicle acquiring its slot at K_max: its sampled Hermite curve peaked at
# K = 2.8304 between samples (K_max = 2.83). Team's limit gate clamps such pieces.
formations_add_scenario_test(NAME scene/lim4b SCENARIO "${_guarantee_scenes}/lim4b.json" LABELS scene)
# 200 aircraft (17 m boxes) 40 m apart in p and q behind a leader asking to turn at the
# limit-based bound 0.00158 1/m both ways: curvilinear slots crowd on the inside of a turn
# (1 − q·K)·Δp, so the team holds the leader to the clearance bound 0.00148 1/m.
formations_add_scenario_test(NAME scene/grid200_turning SCENARIO "${_guarantee_scenes}/grid200_turning.json" LABELS scene
  NO_CONTACTS FORMATION_BY 0 MAX_STATIC_ERROR 1e-6)
# 50 cars packed in a block (3.2 m across and 6.5 m along for 4.5 × 1.8 m bodies, headings
# within ±0.25 rad) acquiring a grid behind a straight leader at 8 m/s. The checker's inflation
# for a packed start assumed two boxes lose 2δ of their gap when both grow by δ; boxes turned
# against each other lose up to 2√2·δ, so inflated neighbours met from the start and every motion
# of either "conflicted": the least-bad one ran into the other. The inflation now keeps a fifth
# of every gap between inflated boxes.
formations_add_scenario_test(NAME scene/packed50 SCENARIO "${_guarantee_scenes}/packed50.json" LABELS scene NO_CONTACTS)
# The sweep's car-packed-straight-20 seed 10: at t = 28.7 s follower 2, without a curve in the
# narrow gap between two columns (4 m apart for 1.8 m cars) with the leader ahead in its lane,
# had no free motion while follower 17 came up behind it on a committed curve; the least-bad
# motion ran it into 17, then into the static 6 and 5. Followers 17 and 7 now give way (event
# `yielded`, checked by Guarantees.AFollowerGivesWayToOneWithNoFreeMotion) and the team is in
# formation at 99.65 s with no contact.
formations_add_scenario_test(NAME scene/packed20_yield SCENARIO "${_guarantee_scenes}/packed20_yield.json" LABELS scene
  NO_CONTACTS FORMATION_BY 110 MAX_STATIC_ERROR 5e-3)
unset(_guarantee_scenes)
