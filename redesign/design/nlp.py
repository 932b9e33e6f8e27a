"""IPOPT through CasADi with the toolkit's quiet defaults, in one place."""

import os

#: Set (to anything) to let CasADi print its evaluation warnings
#: (``nlp_jac_g failed: NaN detected``, ...); ``redesign --verbose`` sets it.
VERBOSE_ENV = "REDESIGN_VERBOSE"


def ipopt_solver(name, nlp, tol=1e-12, max_iter=500, constr_viol_tol=None):
    """``casadi.nlpsol(name, "ipopt", nlp, ...)``, silent unless verbose.

    Parameters
    ----------
    name : str
    nlp : dict
        ``{"x": ..., "f": ..., "g": ...}`` of CasADi expressions.
    tol, max_iter, constr_viol_tol
        IPOPT's options of the same names.

    Notes
    -----
    A NaN met while IPOPT tries a step is handled by its line search; the
    warning CasADi prints then is noise for a user, so it is shown only with
    ``--verbose`` (environment variable :data:`VERBOSE_ENV`).
    """
    import casadi

    # calc_lam_p: the multipliers of the parameters are never used, and computing them
    # after every solve costs a Jacobian (and prints a warning where it is not finite)
    options = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
               "ipopt.tol": tol, "ipopt.max_iter": max_iter, "calc_lam_p": False,
               "show_eval_warnings": bool(os.environ.get(VERBOSE_ENV))}
    if constr_viol_tol is not None:
        options["ipopt.constr_viol_tol"] = constr_viol_tol
    return casadi.nlpsol(name, "ipopt", nlp, options)
