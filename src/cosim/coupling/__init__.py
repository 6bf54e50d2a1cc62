"""The coupling core: the masters that step FMUs together and the plan they follow.

``plan`` compiles the orchestration into typed data (signal table, evaluation and step ops);
``graph`` orders evaluation and finds algebraic loops; ``master`` (Jacobi, Gauss-Seidel) and
``implicit`` (iterated with rollback, accelerated by ``acceleration``) run it; ``sources`` are
the known time functions (track, steps, sines) fed into inputs.
"""
