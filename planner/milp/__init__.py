"""The thesis's MILP formulations, built from coefficient arrays and solved with OR-Tools.

``lp`` holds the array model builder, ``blocks`` the shared constraint blocks
(each written once), the formulation modules compose them, ``solve`` runs a
backend and ``plan`` extracts a typed result.
"""
