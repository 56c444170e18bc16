# Scenario of paper task 3: a 25 x 25 cm foam plate on top of each vehicle, from before take-off.
# Flat-plate drag coefficient 1.2; 60 g per plate, so the bar (155 g) and the two plates make the
# paper's "combined load" of 275 g.

name: drag-plates
description: Foam drag plates (0.0625 m^2, Cd 1.2, 60 g) on both vehicles from the start.

drag_plates:
  area_m2: 0.0625
  drag_coefficient: 1.2
  mass_kg: 0.06
