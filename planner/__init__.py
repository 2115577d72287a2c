"""ctgplan.planner: the vehicle model and the thesis's MILP formulations.

``vehicle`` holds the 9-state model (exactly discretized hover and cruise
modes); ``milp`` the formulations (single goal, multiple waypoints, terrain
fit, contour flight, and the obstacle-avoidance baseline), their solver
backends and the typed plans they return.
"""
