# The fields report (stage `fields_report`, reports/fields.md): besides every step with a defined direction,
# the angular errors of the steps at least this long (meters), labelled "walking": on univ (students003) 15 %
# and on zara2 24 % of the direction-defined future steps are shorter than 0.1 m, mostly the jitter of people
# standing still (issue 34, cause 3).
walking_step_m: 0.1
