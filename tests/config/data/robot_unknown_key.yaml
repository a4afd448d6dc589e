# A robot file with a typo in a top-level key ("limts"): load_robot must name it, its line and
# column, and suggest "limits".
kinematics: {}
limts: {}
