"""Figures of the continuous-design kinds (LQR, inverse LQR, placement): poles and steps."""

import numpy as np


def _gains_to_plot(problem, result):
    """(label, G) pairs shown in the step-response and pole panels."""
    laws = [(f"law {k}", np.array([v[0]])) for k, v in problem.model.CONTROL_LAWS.items()]
    if problem.kind == "lqr-sweep":
        return [(c["case"], np.atleast_2d(np.array(c["gains"]["G"], float)))
                for c in result.cases]
    if "G" in result.gains:
        G = np.atleast_2d(np.array(result.gains["G"], float))
        same = [name for name, L in laws if np.array_equal(L, G)]
        label = f"this design (= {same[0]})" if same else "this design"
        extra = []
        if problem.kind == "region-placement" and (result.certificate or {}).get("lmi_G"):
            label = "minimum-norm design"
            extra = [("LMI design (certificate)",
                      np.atleast_2d(np.array(result.certificate["lmi_G"], float)))]
        return [(label, G)] + extra + [(n, L) for n, L in laws if n not in same]
    return laws


def plot_lst(problem, result, plt):
    from ..analysis.response import step_response

    A, B = problem.model.state_space(problem.model_params)
    fig, (ax_s, ax_t) = plt.subplots(1, 2, figsize=(12, 4.8))
    pairs = _gains_to_plot(problem, result)
    if problem.kind == "inverse-lqr":
        w = np.logspace(-2, 6, 2000)
        for i, (label, G) in enumerate(pairs):
            L = np.array([(G @ np.linalg.solve(1j * x * np.eye(A.shape[0]) - A, B))[0, 0]
                          for x in w])
            ax_s.semilogx(w, np.abs(1 + L), f"C{i}-", label=label)
        ax_s.axhline(1.0, color="k", lw=0.8)
        ax_s.set_xlabel("omega, rad/s")
        ax_s.set_ylabel("|1 + G (jwI - A)^-1 B|")
        ax_s.set_title("Kalman's condition: optimal only if >= 1 everywhere", fontsize=9)
        ax_s.set_ylim(0, 3)
    else:
        for i, (label, G) in enumerate(pairs):
            p = np.linalg.eigvals(A - B @ G)
            p = p[np.abs(p) < 1e3]  # the -9700 gimbal pole of the LQR designs is off scale
            ax_s.plot(p.real, p.imag, "x", color=f"C{i % 10}", ms=8, label=label)
        if problem.kind == "region-placement":
            reg = problem.design["region"]
            t = np.linspace(-np.pi / 2, np.pi / 2, 200)
            ax_s.plot(-reg["radius"] * np.cos(t), reg["radius"] * np.sin(t), "k:", lw=0.8)
            ax_s.axvline(-reg["alpha"], color="k", lw=0.8, ls="--")
            th = np.arccos(reg["zeta"])
            r = np.array([0, reg["radius"]])
            ax_s.plot(-r * np.cos(th), r * np.sin(th), "k-.", lw=0.8)
            ax_s.plot(-r * np.cos(th), -r * np.sin(th), "k-.", lw=0.8)
            ax_s.set_xlim(-80, 2)
            ax_s.set_ylim(-60, 60)
        ax_s.axhline(0, color="0.8", lw=0.5)
        ax_s.axvline(0, color="0.8", lw=0.5)
        ax_s.set_xlabel("Re s")
        ax_s.set_ylabel("Im s")
        ax_s.set_title("closed-loop poles (|s| < 1000)", fontsize=9)
    ax_s.legend(fontsize=7)
    if result.closed_loop and result.closed_loop.get("domain") == "z":
        ax_t.text(0.5, 0.5, "discrete design: see the JSON result", ha="center")
    else:
        from ..models import first_output

        row, output = first_output(problem.model, problem.model_params, A.shape[0])
        for i, (label, G) in enumerate(pairs):
            Acl = A - B @ G
            if np.linalg.eigvals(Acl).real.max() >= 0:
                continue  # an unstable loop has no final value to scale by
            dc = float(row @ -np.linalg.solve(Acl, B[:, 0]))
            if not dc:
                continue
            t, y = step_response(A, B, G, 1.0 / dc, row, t_final=12.0)
            ax_t.plot(t, y, f"C{i % 10}-", label=label)
        ax_t.set_xlabel("time, s")
        ax_t.set_ylabel(f"{output} / its final value (step on the first input)")
        ax_t.set_title("linear closed-loop step response", fontsize=9)
        ax_t.legend(fontsize=7)
    fig.suptitle(f"{problem.name}: {result.status}", fontsize=10)
    fig.tight_layout()
    return fig
