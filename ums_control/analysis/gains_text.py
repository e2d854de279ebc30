"""The words of ``ums-control check-gains``: a :func:`~ums_control.core.gain_analysis.
check_gains` report explained, line by line (docs/systems.md, docs/offline.md).

:func:`render_check_gains` takes the JSON-ready report (FJM, USV or a class-(1) system)
and returns the text the command prints, wrapped to :data:`RENDER_WIDTH`; each check is
a ``[PASS]``/``[WARNING]``/``[FAIL]`` (or ``[INFO]``) line, what was computed under it,
and what to change when it fails. No numbers are computed here.
"""

from __future__ import annotations

import textwrap
from typing import Any

from ..core.gain_sliding import SLOW_DECAY_RATE

RENDER_WIDTH = 99
"""Lines of :func:`render_check_gains` are wrapped to this width."""

_ERROR_TITLES = {"m": "link-mass", "K": "spring-stiffness"}

__all__ = ["RENDER_WIDTH", "render_check_gains"]


def _wrap(lines: list[str]) -> str:
    """Join lines, wrapping those wider than RENDER_WIDTH under their own indent."""
    out: list[str] = []
    for line in lines:
        if len(line) <= RENDER_WIDTH:
            out.append(line)
            continue
        indent = " " * (len(line) - len(line.lstrip()))
        out += textwrap.wrap(
            line.strip(),
            RENDER_WIDTH,
            initial_indent=indent,
            subsequent_indent=indent + "   ",
            break_on_hyphens=False,
        )
    return "\n".join(out) + "\n"


def _verdict(ok: bool, warn: bool = False) -> str:
    if not ok:
        return "FAIL"
    return "WARNING" if warn else "PASS"


def _roots_text(roots: list[list[float]]) -> str:
    out = []
    for re, im in roots:
        if abs(im) < 1e-12:
            out.append(f"{re:.4g}")
        else:
            out.append(f"{re:.4g}{'+' if im >= 0 else '-'}{abs(im):.4g}j")
    return ", ".join(out)


def _model_error_lines(me: dict[str, Any]) -> list[str]:
    """One :func:`model_error` part of :func:`render_check_gains`."""
    ok = bool(me["holds_layer"] and me["within_band"] and me["loop_stable"])
    name = me["parameter"]
    shares = " and ".join(
        f"{sh:.3g} at w = {om:g} rad/s" for sh, om in zip(me["share"], me["frequencies"])
    )
    text = (
        f"Information only, not counted in overall. The error adds {me['term']} to dS/dt; "
        f"S stays in |S| <= phi only if {me['switching_formula']}: {me['switching']:.4g} "
        f"against {me['switching_needed']:.4g} needed "
        f"({'holds' if me['holds_layer'] else 'does NOT hold'}). With {name} "
        f"x{me['worst_factor']:g} the motor angle the link needs moves by up to "
        f"{me['reference_shift']:.3g} rad, and with S in the layer (rate kappa = "
        f"{me['layer_rate']:.4g} 1/s, c = {me['coupling_text']} = {me['coupling']:.4g}) "
        "the link keeps "
        f"|H(jw)| = (K/I)|(jw + a)(jw + kappa) + (K/I)c + q1|/|D(jw)| of it ({shares}; "
        "docs/offline.md): about "
        f"{me['link_error']:.3g} rad "
        f"of link error against the 2 % band of {me['band']:.3g} rad "
        f"({'within' if me['within_band'] else 'OUTSIDE'}). The loop with the error, "
        "D(s) = (s + kappa)p(s) + q1(s^2 + w) + (K/I)(q2 - q1), "
        + (
            f"decays at {me['loop_decay_rate']:.3g} 1/s at the slowest ({name} "
            f"x{me['loop_factor']:g})."
            if me["loop_stable"]
            else f"GROWS at {-me['loop_decay_rate']:.3g} 1/s with {name} x{me['loop_factor']:g}."
        )
    )
    lines = [
        f"[{_verdict(True, not ok)}] {_ERROR_TITLES[name]} error of +-{100.0 * me['rel']:g} % "
        f"({name}; plant only; linearised, true states)",
        *textwrap.wrap(text, RENDER_WIDTH, initial_indent="  ", subsequent_indent="  "),
    ]
    if not me["holds_layer"]:
        raise_what = "k1 + k2*phi" if me["controller"] == "hsmc" else "k1 + k2"
        lines.append(
            "  -> outside the layer the reaching law cannot hold S and the link may be lost: "
            f"raise {raise_what}."
        )
    if not me["loop_stable"]:
        lines.append(
            "  -> the error's term in dS/dt feeds the spring deflection back into S and the loop "
            "grows: the link is lost (raise a = sigma1'(0), or lower phi for a faster layer)."
        )
    if not me["within_band"]:
        lines.append(
            "  -> the nominal feed-forward leaves this error on the link; a smaller share needs "
            "(beta/alpha)*b large against a*(K + m g L cos x3d)/K (and a > b), which the "
            "first command pays for (docs/studies.md)."
        )
    return lines


def _region_lines(rg: dict[str, Any]) -> list[str]:
    """The :func:`model_error_region` part of :func:`render_check_gains`."""
    head = (
        f"[INFO] fastest sliding dynamics with {' and '.join(rg['parameters'])} off by "
        f"+-{100.0 * rg['rel']:g} % under a {rg['peak']:g} N·m first command (linearised, "
        "true states)"
    )
    text = (
        f"On a {rg['points']}^3 grid of linear-sigma gains (a, b, beta/alpha), with k1 + k2 the "
        "least that holds the layer against each error, "
    )
    best = rg["fastest"]
    if best is None:
        text += (
            "no gain set keeps the link error within the 2 % band with a > b and |u_0| within "
            "the budget."
        )
    else:
        text += (
            f"{rg['kept']} keep the link error within the 2 % band ({rg['band']:.3g} rad) with "
            f"a > b and |u_0| <= {rg['peak']:g} N·m. All of them have a <= {rg['max_a']:.3g}. "
            f"The fastest (a = {best['a']:.3g}, b = {best['b']:.3g}, beta/alpha = "
            f"{best['beta_over_alpha']:.3g}, k1 + k2 = {best['k']:.3g}, u_0 = "
            f"{best['first_command']:.3g} N·m) decays at {best['decay_rate']:.3g} 1/s (time "
            f"constant {1.0 / best['decay_rate']:.3g} s)."
        )
    wrapped = textwrap.wrap(text, RENDER_WIDTH, initial_indent="  ", subsequent_indent="  ")
    return [head, *wrapped]


def _layer_lines(ly: dict[str, Any], held: dict[str, Any] | None) -> list[str]:
    """The boundary-layer scan of :func:`model_error_region` in :func:`render_check_gains`."""
    rates = ly["layer_rates"]
    head = (
        f"[INFO] the same with S in a boundary layer of rate kappa = alpha(k1 + k2)/phi from "
        f"{rates[0]:g} to {rates[-1]:g} 1/s (linearised, true states)"
    )
    text = (
        f"On a {ly['points']}^3 grid times {len(rates)} layer rates (phi = alpha(k1 + k2)/kappa; "
        "a layer wider than |S0| pays kappa |S0|/alpha in u_0 instead of k1 + k2), "
    )
    best = ly["fastest"]
    if best is None:
        text += "no gain set keeps the link error within the 2 % band within the budget."
    else:
        text += (
            f"{ly['kept']} keep the link error within the band, all with kappa >= "
            f"{ly['min_layer_rate']:.4g} 1/s. The fastest (a = {best['a']:.3g}, b = "
            f"{best['b']:.3g}, beta/alpha = {best['beta_over_alpha']:.3g}, kappa = "
            f"{best['layer_rate']:.4g} 1/s) decays at {best['decay_rate']:.3g} 1/s"
        )
        if held is not None and held["fastest"] is not None:
            faster = best["decay_rate"] > held["fastest"]["decay_rate"]
            text += (
                f", {'faster' if faster else 'no faster'} than with S held at 0 "
                f"({held['fastest']['decay_rate']:.3g} 1/s)."
            )
        else:
            text += "."
    wrapped = textwrap.wrap(text, RENDER_WIDTH, initial_indent="  ", subsequent_indent="  ")
    return [head, *wrapped]


def _spr_lines(spr: dict[str, Any]) -> list[str]:
    """The Lemma 3 part (FJM and class (1) alike), ending with a blank line."""
    lines: list[str] = []
    lines.append(f"[{_verdict(spr['satisfied'])}] observer SPR condition (Lemma 3)")
    lines.append(
        "  H1 = (mu1 s + mu2)/(s^2 + eta1 s + eta2), H2 = (mu3 s + mu4)/(s^2 + eta3 s + eta4)"
    )
    lines.append("  must be strictly positive real: 0 < mu2 < mu1*eta1 and 0 < mu4 < mu3*eta3.")
    lines.append(f"  ({spr['applies_to']}.)")
    for i, (cond, marg) in enumerate(zip(spr["conditions"], spr["margins"])):
        ok = spr["channels"][i]
        lines.append(f"  H{i + 1}: {cond}  margin {marg:+.4g}  {'ok' if ok else 'VIOLATED'}")
    for i in range(2):
        lines.append(
            f"  H{i + 1}: min Re H(jw) over 0 <= w <= {spr['omega_max']:.4g} rad/s = "
            f"{spr['min_re_h'][i]:+.4g} at w = {spr['omega_at_min'][i]:.4g} rad/s"
            + (
                f" (Re H < 0 above w = {spr['re_h_zero_crossing'][i]:.4g} rad/s)"
                if spr["re_h_zero_crossing"][i] is not None
                else ""
            )
        )
    if not all(spr["hurwitz"]):
        lines.append("  denominators not Hurwitz: every eta must be > 0.")
    if not spr["satisfied"]:
        lines.append(
            "  -> the Lyapunov/passivity proof of the observer does not apply; lower mu2 (mu4)"
            " below mu1*eta1 (mu3*eta3) or raise mu1, eta1 (mu3, eta3)"
            " (config/fjm_pbsmo_pbhsmc_spr.yaml halves the bound)."
        )
    lines.append("")
    return lines


def _layer_text(bl: dict[str, Any]) -> list[str]:
    """The FJM's / a class-(1) system's discrete boundary layer, ending with a blank line."""
    lines: list[str] = []
    lines.append(f"[{_verdict(bl['stable'], not bl['monotone'])}] discrete boundary layer")
    lines.append(
        "  Inside |S| < phi the sampled reaching law contracts S by (1 - rho) per sample;"
    )
    lines.append(
        f"  {bl['controller']}: rho = {bl['formula']} = {bl['ratio']:.4g} "
        f"(dt = {bl['dt']:g} s, phi = {bl['phi']:g}); stable iff rho < 2, "
        "no sign alternation iff rho < 1."
    )
    if not bl["stable"]:
        lines.append("  -> lower k1 + k2 (or alpha), widen phi or sample faster.")
    elif not bl["monotone"]:
        lines.append("  -> S alternates sign each sample (chattering); aim for rho < 1.")
    lines.append("")
    return lines


def _fjm_sliding_lines(sd: dict[str, Any]) -> list[str]:
    """The FJM's linearised sliding dynamics (closed form), ending with a blank line."""
    lines: list[str] = []
    slow = bool(sd["stable"] and sd["slowest_decay_rate"] < SLOW_DECAY_RATE)
    lines.append(f"[{_verdict(sd['stable'], slow)}] linearised sliding dynamics on S = 0")
    lines.append(f"  {sd['characteristic_polynomial']} = 0,")
    lines.append(
        f"  a = sigma1'(0) = {sd['a']:.4g}, b = sigma2'(0) = {sd['b']:.4g} ({sd['sigma']}), "
        f"beta/alpha = {sd['beta_over_alpha']:.4g}, K/I = {sd['k_over_i']:.4g},"
    )
    lines.append(
        f"  G = (m g L/I) cos x3d in [{sd['G_range'][0]:.4g}, {sd['G_range'][1]:.4g}] 1/s^2 "
        f"along the reference (x3d in [{sd['x3d_range'][0]:.3g}, {sd['x3d_range'][1]:.3g}] rad)."
    )
    lines.append(f"  roots at G min: {_roots_text(sd['roots']['G_min'])}")
    lines.append(f"  roots at G max: {_roots_text(sd['roots']['G_max'])}")
    lines.append(
        f"  max real part {sd['max_real_part']:+.4g} 1/s: slowest decay rate "
        f"{sd['slowest_decay_rate']:.4g} 1/s (time constant "
        + (
            f"{1.0 / sd['slowest_decay_rate']:.3g} s)."
            if sd["slowest_decay_rate"] > 0
            else "none: a mode grows)."
        )
    )
    lines.append(
        f"  Routh: {sd['routh_condition']} ({'holds' if sd['routh_a_gt_b'] else 'fails'});"
    )
    lines.append(f"  {sd['routh_extra_conditions']}.")
    if not sd["stable"]:
        lines.append("  -> make a = sigma1'(0) larger than b = sigma2'(0) (raise c1*lambda1).")
    elif slow:
        lines.append(
            "  -> slow: errors on S = 0 decay as exp(-rate*t) (time constant > 5 s);"
            " raise a and beta/alpha for faster settling."
        )
    lines.append("")
    return lines


def _usv_text(report: dict[str, Any]) -> str:
    """The USV's report: the singular horizon and the two boundary layers."""
    lines: list[str] = []
    sh = report["singular_horizon"]
    bl = report["boundary_layer"]
    within = bool(sh["within_duration"])
    t_s = sh["time_to_singular"]
    lines.append(f"USV gain analysis (design.md §5), scenario {report.get('scenario', '?')}")
    lines.append("")
    lines.append(f"[{_verdict(not within)}] singular horizon of tau_r (Eq. 55)")
    lines.append(
        f"  1/(alpha*z1 - beta) is singular at z1 = beta/alpha = {sh['z1_singular']:.6g} m."
    )
    t_txt = "never" if t_s is None else f"at t = {t_s:.6g} s"
    lines.append(
        f"  The reference z1d = {sh['z1d_rate']:.4g}*t reaches it {t_txt}; run duration "
        f"{sh['duration']:g} s: {'INSIDE the run' if within else 'outside the run'}."
    )
    lines.append(
        "  Near it tau_r grows without bound; keep beta/alpha far beyond the distance "
        "travelled (raise beta or lower alpha) or stop before it."
    )
    lines.append("")
    rs = bl["ratios"]
    lines.append(f"[{_verdict(bl['stable'], not bl['monotone'])}] discrete boundary layer")
    lines.append(
        "  Inside |S| < phi the sampled reaching law contracts S by (1 - rho) per sample;"
    )
    lines.append(f"  stable iff rho < 2 (dt = {bl['dt']:g} s, phi = {bl['phi']:g}).")
    lines.append(
        f"  S1 (tau_r): rho = (k1/phi + k2)*dt = {rs['S1']:.4g};  "
        f"S2 (tau_u): rho = (k3/phi + k4)*dt = {rs['S2']:.4g}."
    )
    if not bl["stable"]:
        lines.append("  -> lower k2/k4, widen phi or sample faster.")
    lines.append("")
    lines.append(f"overall: {'PASS' if report['ok'] else 'FAIL'}")
    return _wrap(lines)


def _class1_sliding_lines(sd: dict[str, Any]) -> list[str]:
    """A class-(1) system's sliding dynamics (the Jacobian form), ending with a blank line."""
    slow = bool(sd["stable"] and sd["slowest_decay_rate"] < SLOW_DECAY_RATE)
    sign, needed, ratio = sd["kappa_sign"], sd["beta_sign_needed"], sd["beta_over_alpha"]
    t0, t1 = sd["t_range"]
    k0, k1 = sd["kappa_range"]
    w0, w1 = sd["w_range"]
    rate = sd["slowest_decay_rate"]
    holds = {True: "holds", False: "FAILS"}
    lines = [
        f"[{_verdict(sd['stable'], slow)}] linearised sliding dynamics on S = 0 "
        "(the Jacobian of f2 along the reference)",
        f"  {sd['characteristic_polynomial']} = 0, kappa = df2/dx1, w = -df2/dx3,",
        f"  a = sigma1'(0) = {sd['a']:.4g}, b = sigma2'(0) = {sd['b']:.4g} ({sd['sigma']}), "
        f"beta/alpha = {ratio:+.4g};",
        f"  along the reference ({sd['window']}, t in [{t0:.4g}, {t1:.4g}] s, "
        f"{sd['samples']} samples): kappa in [{k0:.4g}, {k1:.4g}] ({sign}), "
        f"w in [{w0:.4g}, {w1:.4g}].",
        f"  roots at w min: {_roots_text(sd['roots']['w_min'])}",
        f"  roots at w max: {_roots_text(sd['roots']['w_max'])}",
        f"  max real part {sd['max_real_part']:+.4g} 1/s at t = {sd['t_at_max_real_part']:.4g} s: "
        f"slowest decay rate {rate:.4g} 1/s (time constant "
        + (f"{1.0 / rate:.3g} s)." if rate > 0 else "none: a mode grows)."),
        f"  Routh: kappa*(beta/alpha)*(a - b) > 0 {holds[sd['routh_coupling']]} and "
        f"a*w + kappa*(beta/alpha)*b > 0 {holds[sd['routh_constant']]} along the reference.",
    ]
    if needed is not None:
        lines.append(
            f"  kappa is {sign} along the reference and a {'>' if sd['a'] > sd['b'] else '<'} b, "
            f"so beta must be {needed}: beta/alpha = {ratio:+.4g} is "
            + ("right." if sd["beta_sign_ok"] else "the WRONG sign.")
        )
    vel = sd["velocity_terms"]
    if sd["full_jacobian_max_real_part"] is not None:
        lines.append(
            f"  f2 also depends on the velocities along the reference (max |df2/dx2| = "
            f"{vel['df2_dx2']:.3g}, max |df2/dx4| = {vel['df2_dx4']:.3g}), which this polynomial "
            "leaves out; with them, (s^2 - q s + w)(s + a) + (beta/alpha)(kappa + p s)(s + b) "
            f"(p = df2/dx2, q = df2/dx4) has max real part "
            f"{sd['full_jacobian_max_real_part']:+.4g} 1/s (information)."
        )
    if sign == "changes sign":
        lines.append(
            "  -> kappa = df2/dx1 changes sign (or is 0) along the reference: no fixed sign of "
            "beta keeps kappa*(beta/alpha)*(a - b) > 0 throughout; choose a reference where the "
            "coupling keeps its sign."
        )
    elif not sd["beta_sign_ok"] and needed is not None:
        lines.append(
            "  -> kappa < 0 along the reference: beta must be negative (flip its sign)."
            if sign == "negative"
            else f"  -> beta must be {needed} (flip its sign)."
        )
    elif not sd["stable"] and not sd["routh_coupling"]:
        lines.append(
            "  -> a = b leaves kappa*(beta/alpha)*(a - b) = 0: make a = sigma1'(0) larger than "
            "b = sigma2'(0) (raise c1*lambda1)."
        )
    elif not sd["stable"]:
        lines.append("  -> a*w + kappa*(beta/alpha)*b <= 0 somewhere: raise b or |beta/alpha|.")
    elif slow:
        lines.append(
            "  -> slow: errors on S = 0 decay as exp(-rate*t) (time constant > 5 s);"
            " raise a and |beta/alpha| for faster settling."
        )
    lines.append("")
    return lines


def _eso_lines(eso: dict[str, Any] | None) -> list[str]:
    """The extended observer's check (docs/design.md §9.2); nothing when it is off."""
    if eso is None:
        return []
    lines = [
        f"[{'PASS' if eso['stable'] else 'FAIL'}] disturbance observer (extension, not in the "
        "paper; docs/design.md §1.6, §9.2)",
        "  error per channel s^3 + eta_a s^2 + eta_b s + l: Hurwitz iff eta_a*eta_b > l;",
        "  its explicit-Euler step stable iff the spectral radius of I + dt*A < 1.",
    ]
    for name, c in zip(("x1, d1", "x3, d2"), eso["channels"]):
        ea, eb = c["eta"]
        lines.append(
            f"  {name}: eta_a*eta_b = {ea * eb:.6g} > l = {c['l']:.6g}: margin "
            f"{c['routh_margin']:+.4g}; Euler radius {c['radius']:.6f}"
        )
    lines.append("")
    return lines


def _class1_text(report: dict[str, Any]) -> str:
    """A class-(1) system's report: SPR, the Jacobian sliding dynamics, the boundary layer."""
    lines = [
        f"Class-(1) gain analysis (docs/design.md §5), scenario {report.get('scenario', '?')}, "
        f"system {report.get('system', '?')}",
        "",
        *_spr_lines(report["spr"]),
        *_class1_sliding_lines(report["sliding_dynamics"]),
        *_layer_text(report["boundary_layer"]),
        *_eso_lines(report.get("disturbance_observer")),
        f"[INFO] model-error estimates and region: {report['model_error']}.",
        "",
        f"overall: {'PASS' if report['ok'] else 'FAIL'}",
    ]
    return _wrap(lines)


def render_check_gains(report: dict[str, Any]) -> str:
    """A person-readable, multi-line explanation of a :func:`check_gains` report."""
    if "singular_horizon" in report:  # the USV's analysis
        return _usv_text(report)
    sd = report["sliding_dynamics"]
    if "kappa_range" in sd:  # a class-(1) system's: the Jacobian form
        return _class1_text(report)
    lines: list[str] = []
    lines.append(f"FJM gain analysis (docs/design.md §5), scenario {report.get('scenario', '?')}")
    lines.append("")
    lines += _spr_lines(report["spr"])
    lines += _fjm_sliding_lines(sd)
    lines += _layer_text(report["boundary_layer"])
    for est in report.get("model_error", {}).values():
        lines += _model_error_lines(est)
        lines.append("")
    if "model_error_region" in report:
        lines += _region_lines(report["model_error_region"])
        lines.append("")
    if "model_error_layer" in report:
        lines += _layer_lines(report["model_error_layer"], report.get("model_error_region"))
        lines.append("")
    lines.append(f"overall: {'PASS' if report['ok'] else 'FAIL'}")
    return _wrap(lines)
