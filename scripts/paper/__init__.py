"""The paper's examples reproduced (scripts/reproduce_paper.py): runs, figures, CPU tables.

``runner`` executes ``ancf-petsc run`` / ``modes`` as subprocesses and keeps every run's
summary; ``plots`` draws the paper-style figures; ``experiments`` defines, per section of the
paper, the runs, figures, tables and measured claims.
"""
