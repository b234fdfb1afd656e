"""A self-contained HTML report (figures embedded) of one run directory.

The theory sections are drawn from the :class:`~stresscorr.comparison.Comparison`, the
rest (sizes, force balance, measured elastic constants, provenance) from the summary.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

from .elastic_cache import copy_label
from .results import atomic_write

if TYPE_CHECKING:
    from .comparison import Comparison

__all__ = ["write_report"]

_CSS = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; max-width: 960px;
       margin: 2em auto; padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { font-size: 1.25em; margin-top: 1.8em;
     border-bottom: 1px solid #ddd; padding-bottom: 0.2em; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.95em; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.7em; text-align: left; }
th { background: #f3f3f3; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.9em; color: #555; margin-top: 0.3em; }
.good { color: #1a7f37; font-weight: 600; } .bad { color: #b42318; font-weight: 600; }
.mid { color: #9a6700; font-weight: 600; }
pre { background: #f6f8fa; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
.small { font-size: 0.85em; color: #555; }
"""


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(path.stem)}" src="data:image/png;base64,{data}">'


def _grade(value: float, good: float, fair: float, *, higher_is_better: bool = True) -> str:
    if value is None:
        return ""
    ok = value >= good if higher_is_better else value <= good
    mid = value >= fair if higher_is_better else value <= fair
    return "good" if ok else ("mid" if mid else "bad")


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return html.escape(str(value))


def write_report(
    run_dir: str | Path, summary: Mapping[str, Any], figures: Mapping[str, tuple[str, str]], *, comparison: "Comparison"
) -> Path:
    """Write ``run_dir/report.html``.

    Parameters
    ----------
    summary : mapping
        The run's ``summary.json`` content.
    figures : mapping
        ``key -> (png file name in run_dir/figures, caption)`` in display order.
    comparison : Comparison, keyword-only
        The theory comparison the summary was made from.
    """
    cmp = comparison
    run_dir = Path(run_dir)
    s = summary
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>stresscorr report: {html.escape(str(s.get('system', '')))}</title><style>{_CSS}</style></head><body>"]
    parts.append(f"<h1>Stress-stress correlations: {html.escape(str(s.get('system', '')))}</h1>")
    parts.append(
        f"<p class='small'>stresscorr {html.escape(str(s.get('stresscorr_version', '?')))} &middot; "
        + (f"{s['n_particles_analysed']} of {s.get('n_particles', '?')} particles analysed"
           if s.get("n_particles_analysed") not in (None, s.get("n_particles"))
           else f"{s.get('n_particles', '?')} particles")
        + f" &middot; {s.get('n_samples', '?')} samples"
        + (f" ({s['n_failed']} failed)" if s.get("n_failed") else "")
        + f" &middot; {html.escape(str(s.get('created', '')))}</p>"
    )

    parts.append("<h2>Agreement with elasticity theory</h2>")
    model = cmp.model.label
    parts.append(
        "<p>R<sup>2</sup> of the measured angular profile C(&theta;) over the band "
        f"{_fmt(s.get('q_band', ['?', '?'])[0])} &lt; |q|a &le; {_fmt(s.get('q_band', ['?', '?'])[1])} against the prediction of the "
        f"<b>{html.escape(str(model))}</b> model, evaluated on the same q points and binned the same way. "
        "R<sup>2</sup> (the headline, as in summary.json and the figures): both divided by the maximum of the fitted "
        "C<sub>xxxx</sub> profile (for the isotropic model the shape is parameter-free and only the amplitude is fitted), "
        "with its jackknife error and the null baseline beside it. Last column: the paper's normalisation, the data divided "
        "by its own maximum (biased upwards by noise). 1 is perfect; &le; 0 means no better than a constant.</p>"
    )
    r2 = cmp.r2
    r2p = cmp.r2_paper_normalisation
    r2e = cmp.r2_stderr or {}
    r2n = cmp.r2_null or {}
    fne = s.get("theory_r2_null_fne")
    fne_head = "<th>null (force network)</th>" if fne else ""
    rows = "".join(
        f"<tr><td>C<sub>{k}</sub></td><td class='num {_grade(v, 0.9, 0.6)}'>{_fmt(v)}</td>"
        f"<td class='num'>{_fmt(r2e.get(k, float('nan')))}</td>"
        f"<td class='num'>{_fmt(r2n[k]) if k in r2n else '&ndash;'}</td>"
        + (f"<td class='num'>{_fmt(fne.get(k, float('nan')))}</td>" if fne else "")
        + f"<td class='num'>{_fmt(r2p.get(k, float('nan')))}</td></tr>"
        for k, v in r2.items()
    )
    mean_r2 = cmp.r2_mean
    null_mean = s.get("theory_r2_null_mean")
    fne_mean = (f"<th class='num'>{_fmt(s.get('theory_r2_null_fne_mean'))} &plusmn; "
                f"{_fmt(s.get('theory_r2_null_fne_spread'))}</th>") if fne else ""
    parts.append(
        "<table><tr><th>component</th><th>R<sup>2</sup></th><th>&plusmn; (jackknife)</th><th>null (shuffled)</th>"
        f"{fne_head}<th>R<sup>2</sup> (paper norm.)</th></tr>{rows}"
        f"<tr><th>mean</th><th class='num {_grade(mean_r2, 0.9, 0.6)}'>{_fmt(mean_r2)}</th>"
        f"<th class='num'>{_fmt(cmp.r2_mean_stderr) if cmp.r2_mean_stderr is not None else ''}</th>"
        f"<th class='num'>{_fmt(null_mean) if null_mean is not None else ''}</th>{fne_mean}<th></th></tr></table>"
    )
    excess = s.get("theory_r2_excess_over_fne")
    if excess:
        info = s.get("theory_null_fne") or {}
        parts.append(
            "<p>What the two nulls test. <b>Shuffled</b>: the stresses permuted among the particles, which destroys "
            "spatial structure and force balance together: it asks whether there is any pattern at all. <b>Force "
            f"network</b> ({info.get('draws', '?')} draws, seed {html.escape(str(info.get('seed', '?')))}): random forces "
            "drawn from the data's own force distribution on the measured contact network, made exactly balanced on "
            "the interior particles and fitted like the data: it asks whether the data hold more than force balance on "
            "their network (in 2D the isotropic stress-only ensemble is this ensemble). The data's excess over it: "
            f"<b>{_fmt(excess['value'])} &plusmn; {_fmt(excess['stderr'])}</b> in the mean R<sup>2</sup> (error: the data's "
            "jackknife and the draws' spread in quadrature).</p>")
    null = s.get("theory_null") or {}
    parts.append(
        "<p class='small'>&plusmn;: jackknife standard error over samples (leave one out, refit, recompute); frames of one "
        "experiment are not independent samples, so for them it is a lower bound. Null: the same R<sup>2</sup> of the same "
        f"fitted prediction for the {html.escape(str(null.get('method', 'shuffled stresses')))}"
        + (f" (seed {html.escape(str(null.get('seed')))})" if null.get("seed") is not None else "")
        + (f"; {html.escape(str(null['note']))}" if null.get("note") else "") + ".</p>"
    )
    if cmp.chi2_reduced is not None:
        parts.append(
            f"<p class='small'>Fit to the maps: reduced &chi;<sup>2</sup> = {_fmt(cmp.chi2_reduced)} "
            f"with {cmp.dof} degrees of freedom (measured standard errors; with few samples a perfect "
            "model still gives &gt; 1, see stresscorr.fitting).</p>"
        )
    if s.get("n_failed"):
        items = "".join(
            f"<li>sample {html.escape(str(f.get('index')))} (seed {html.escape(str(f.get('seed')))}): "
            f"{html.escape(str(f.get('error')))} &mdash; log: {html.escape(str(f.get('log')))}</li>"
            for f in s.get("failed_samples", [])
        )
        parts.append(f"<p class='bad'>{s['n_failed']} sample(s) failed and are not in the averages:</p><ul>{items}</ul>")
    if s.get("n_excluded"):  # stresscorr.screening: samples without stress, tensile contacts
        labels = "; ".join(f"{e.get('label')}: {e.get('reason')}" for e in s.get("excluded_samples", []))
        parts.append(f"<p class='mid'>{s['n_excluded']} sample(s) left out of the averages: {html.escape(labels)}</p>")
    if s.get("n_tensile_contacts"):
        parts.append(f"<p class='mid'>{s['n_tensile_contacts']} tensile contact(s) (f<sub>n</sub> &lt; 0) in "
                     f"{len(s.get('tensile_contacts', {}))} frame(s), "
                     f"{ {'keep': 'kept', 'drop': 'dropped'}.get(s.get('tensile'), html.escape(str(s.get('tensile'))))} "
                     "(<code>[data] tensile</code>; per frame in summary.json).</p>")
    parts.extend(_selection_section(s))
    params = cmp.elastic_parameters
    if params:
        prow = "".join(f"<tr><td>{html.escape(k)}</td><td class='num'>{_fmt(v)}</td></tr>" for k, v in params.items())
        parts.append(f"<h3>Elastic parameters ({html.escape(cmp.elastic_parameters_origin)})</h3><table>{prow}</table>")

    em = s.get("elastic_constants_measured")
    mc = cmp.measured
    if em and mc:
        parts.append("<h2>Independently measured elastic constants</h2>")
        parts.append(
            "<p>Measured on sample 0 (seed " + html.escape(str(em.get("seed"))) + ")"
            + (" on a copy with " + html.escape(copy_label(em["simulation_overrides"]))
               + f" ({em.get('n_particles')} particles; [theory] elastic_simulation)" if em.get("simulation_overrides") else "")
            + " from small affine strains "
            f"(amplitudes {html.escape(', '.join(f'{a:g}' for a in em.get('amplitudes', [])))}, both signs; "
            f"linearity {_fmt(em.get('linearity')) if len(em.get('amplitudes', [])) > 1 else 'not tested: one amplitude'}). With this tensor the prediction has a single free number, "
            "the ensemble prefactor g (k<sub>B</sub>T or the angoricity).</p>"
        )
        parts.append(_constants_table(em))
        r2rows = "".join(
            f"<tr><td>C<sub>{k}</sub></td><td class='num {_grade(v, 0.9, 0.6)}'>{_fmt(v)}</td></tr>" for k, v in mc.r2.items()
        )
        parts.append(
            f"<p>Fitted g = <b>{_fmt(mc.g)} &plusmn; {_fmt(mc.g_stderr)}</b>; R<sup>2</sup> of the profiles with the "
            f"measured tensor (mean {_fmt(mc.r2_mean)}):</p><table><tr><th>component</th><th>R<sup>2</sup></th></tr>{r2rows}</table>"
        )
        for label, value in mc.implied.items():
            parts.append(
                f"<p>{html.escape(label)}: {_fmt(value)} (the fitted value is in the table above).</p>"
            )
    parts.extend(_models_section(s))
    parts.extend(_quality_section(s))

    parts.append("<h2>Force balance</h2>")
    fb = s.get("force_balance_ratio")
    parts.append(
        "<p>Ratio &lang;|q<sub>i</sub>&delta;&sigma;<sub>ij</sub>(q)|<sup>2</sup>&rang; / "
        "&lang;|q|<sup>2</sup>|&delta;&sigma;(q)|<sup>2</sup>&rang; over the low-|q| band: 0 for "
        "force-balanced (transverse) stresses, the value of uncorrelated random stresses for no balance at all "
        f"(see the estimator docs). Measured: <b class='{_grade(fb, 0.05, 0.2, higher_is_better=False)}'>{_fmt(fb)}</b>.</p>"
    )
    if s.get("force_balance_reference") is not None:
        parts.append(f"<p class='small'>Reference value for random, unbalanced stresses: {_fmt(s['force_balance_reference'])}.</p>")
    parts.extend(_split_section(s))
    parts.extend(_time_section(s))

    runs = s.get("sample_steps") or []
    if runs:
        parts.append("<h2>Simulation steps</h2>")
        parts.append(_steps_paragraph(runs, s.get("config", {}).get("simulation", {})))

    parts.append("<h2>Figures</h2>")
    for key, (name, caption) in figures.items():
        path = run_dir / "figures" / name
        if path.exists():
            parts.append(f"<figure id='{html.escape(key)}'>{_img(path)}<figcaption>{html.escape(caption)}</figcaption></figure>")

    parts.append("<h2>Parameters and provenance</h2>")
    timings = s.get("timings", {})
    if timings:
        trow = "".join(f"<tr><td>{html.escape(k)}</td><td class='num'>{v:.1f} s</td></tr>" for k, v in timings.items())
        parts.append(f"<table><tr><th>stage</th><th>time</th></tr>{trow}</table>")
    versions = s.get("versions", {})
    if versions:
        vrow = "".join(f"<tr><td>{html.escape(k)}</td><td>{html.escape(str(v))}</td></tr>" for k, v in versions.items())
        parts.append(f"<table><tr><th>package</th><th>version</th></tr>{vrow}</table>")
    parts.append(f"<p>Seeds: {html.escape(', '.join(map(str, s.get('seeds', []))))}</p>")
    parts.append(f"<pre>{html.escape(json.dumps(s.get('config', {}), indent=2))}</pre>")
    parts.append("</body></html>")
    return atomic_write(run_dir / "report.html", "\n".join(parts).encode("utf-8"))


def _constants_table(em: Mapping[str, Any]) -> str:
    """The measured constants: the 2D ones (C11, C22, C12, C66, K, mu_p, mu_s) or the 3D Voigt matrix."""
    if em.get("voigt") is not None:
        rows = "".join("<tr>" + "".join(f"<td class='num'>{_fmt(float(v))}</td>" for v in row) + "</tr>" for row in em["voigt"])
        cubic = em.get("cubic") or {}
        text = ("<p>Cubic constants: " + ", ".join(f"{html.escape(k)} = {_fmt(v)}" for k, v in cubic.items()) + ".</p>"
                if cubic else "")
        return f"<p>Voigt matrix (xx, yy, zz, yz, xz, xy):</p><table>{rows}</table>{text}"
    c = em.get("constants") or {}
    rows = "".join(f"<tr><td>{k}</td><td class='num'>{_fmt(v)}</td></tr>" for k, v in c.items())
    rows += f"<tr><td>K</td><td class='num'>{_fmt(em.get('bulk_modulus'))}</td></tr>"
    rows += f"<tr><td>&mu;<sub>p</sub> = (C11 &minus; C12)/2</td><td class='num'>{_fmt(em.get('mu_p'))}</td></tr>"
    rows += f"<tr><td>&mu;<sub>s</sub> = C66</td><td class='num'>{_fmt(em.get('mu_s'))}</td></tr>"
    return f"<table><tr><th>constant</th><th>value</th></tr>{rows}</table>"


def _time_section(s: Mapping[str, Any]) -> list[str]:
    """Stress correlations in time: sound speeds, dispersion, the time R^2, window averages (stresscorr.sound)."""
    measured = s.get("sound_speeds_measured")
    if not measured:
        return []
    predicted = s.get("sound_speeds_predicted") or {}
    inputs = s.get("time_correlations") or {}

    def speed(d: Mapping[str, Any], branch: str) -> str:
        return f"{_fmt(d.get(branch))} &plusmn; {_fmt(d.get(branch + '_stderr'))}" if d else "&ndash;"

    rows = "".join(
        f"<tr><td>{name}</td><td class='num'>{speed(measured, name)}</td><td class='num'>"
        f"{_fmt(predicted.get(name)) if predicted else '&ndash;'}</td><td class='num'>"
        f"{_fmt(measured[name] / predicted[name] - 1) if predicted else '&ndash;'}</td></tr>"
        for name in ("longitudinal", "transverse"))
    out = ["<h2>Stress correlations in time</h2>",
           f"<p>C(q, t) of the band modes over each trajectory (errors: jackknife over blocks of time origins). Each mode's "
           f"longitudinal and transverse channels are fitted for their frequency over their first "
           f"{_fmt(inputs.get('fit_periods'))} periods; the speeds average the {measured.get('n_modes')} modes with |q| a &le; "
           f"{_fmt(measured.get('qa_max'))}. The prediction uses the tensor of <i>thermal inputs</i>, the density "
           f"{_fmt(inputs.get('density'))} ({html.escape(str(inputs.get('density_origin')))}) and the friction "
           f"{_fmt(inputs.get('damping'))} ({html.escape(str(inputs.get('damping_origin')))}): nothing is fitted.</p>",
           f"<table><tr><th>branch</th><th>measured speed</th><th>predicted</th><th>relative difference</th></tr>{rows}</table>"]
    r2 = s.get("theory_time_r2_mean")
    if r2 is not None:
        out.append(f"<p>R<sup>2</sup> of C(q, t) against the zero-parameter prediction (each mode's first periods, modes with "
                   f"|q| a &le; {_fmt(measured.get('qa_max'))}): <b class='{_grade(r2, 0.8, 0.5)}'>{_fmt(r2)}</b>.</p>")
    disp = s.get("dispersion") or []
    if disp:
        drows = "".join(
            f"<tr><td>{_fmt(d['qa_low'])}&ndash;{_fmt(d['qa_high'])}</td><td class='num'>{d['n_modes']}</td>"
            f"<td class='num'>{speed(d, 'longitudinal')}</td><td class='num'>{_fmt(d.get('predicted_longitudinal'))}</td>"
            f"<td class='num'>{speed(d, 'transverse')}</td><td class='num'>{_fmt(d.get('predicted_transverse'))}</td></tr>"
            for d in disp)
        out.append("<h3>Dispersion</h3><table><tr><th>|q| a</th><th>modes</th><th>longitudinal</th><th>predicted</th>"
                   f"<th>transverse</th><th>predicted</th></tr>{drows}</table>")
    windows = s.get("window_average") or []
    if windows:
        wrows = "".join(f"<tr><td class='num'>{_fmt(w['tau'])}</td><td class='num'>{_fmt(w['share'])} &plusmn; "
                        f"{_fmt(w['share_stderr'])}</td><td class='num'>{_fmt(w.get('predicted_share'))}</td></tr>"
                        for w in windows)
        out.append("<h3>Window averages</h3><p>The band's stress power left after averaging the stress over a window "
                   "&tau; (1 at &tau; = one frame; what stays at long &tau; is frozen).</p>"
                   f"<table><tr><th>&tau;</th><th>share</th><th>predicted</th></tr>{wrows}</table>")
    return out


def _split_section(s: Mapping[str, Any]) -> list[str]:
    """The force-balanced share per |q| shell against the geometry's ceiling (summary.json ``eb``)."""
    eb = s.get("eb") or {}
    shells = eb.get("shells") or []
    if not shells:
        return []
    predicted = eb.get("predicted") or {}
    fne = all("E_over_T_fne" in sh for sh in shells)
    head = ("<th>balanced forces on the measured network</th>" if fne else "") + "".join(
        f"<th>{html.escape(name)} (predicted)</th>" for name in predicted)
    rows = []
    for k, sh in enumerate(shells):
        pred = (f"<td class='num'>{_fmt(sh['E_over_T_fne'])}</td>" if fne else "") + "".join(
            f"<td class='num'>{_fmt(v[k])}</td>" for v in predicted.values())
        grade = _grade(sh["E_over_T"] / sh["ceiling"] if sh["ceiling"] else None, 0.9, 0.6)
        rows.append(f"<tr><td>{_fmt(sh['qa_low'])}&ndash;{_fmt(sh['qa_high'])}</td><td class='num'>{sh['n_modes']}</td>"
                    f"<td class='num {grade}'>{_fmt(sh['E_over_T'])} &plusmn; {_fmt(sh['E_over_T_stderr'])}</td>"
                    f"<td class='num'>{_fmt(sh['ceiling'])}</td>{pred}</tr>")
    return ["<h3>Force-balanced share per |q| shell (E/B split)</h3>",
            "<p>E/T: the share of each mode's power in the force-balanced stresses (E = tr(&Pi;C), &Pi; the projector onto "
            "q<sub>i</sub>&sigma;<sub>ij</sub> = 0; 1 for a balanced field, near 0 for sound waves, 1/3 (2D) or 1/2 (3D) for "
            "isotropic white noise). The ceiling is what exactly balanced forces give in the same geometry (random "
            f"central forces on the Delaunay network of the same particles, balanced on every particle off the network's "
            f"boundary; same estimator, window and mask; no force of the data enters): over the fitted band measured "
            f"<b>{_fmt(eb.get('E_over_T_mean'))}</b> against a ceiling of {_fmt(eb.get('E_over_T_ceiling_mean'))}.</p>",
            f"<table><tr><th>|q| a</th><th>modes</th><th>E/T</th><th>ceiling</th>{head}</tr>{''.join(rows)}</table>"]


def _models_section(s: Mapping[str, Any]) -> list[str]:
    """Every single model fitted alone by least squares (summary.json ``models``)."""
    models = s.get("models") or {}
    if not models:
        return []
    bins = s.get("angular_bins") or {}
    out = ["<h2>Each model fitted alone</h2>",
           f"<p>Least squares on the band ({s.get('n_band_modes', '?')} modes, {html.escape(str(bins.get('rule', '')))}; "
           f"{_fmt(bins.get('modes_per_bin', '?'))} modes per bin): the parameters with jackknife errors, the mean "
           "R<sup>2</sup> of the binned prediction, and the AIC of the weighted least squares (&chi;<sup>2</sup> with one "
           "weight per component + 2 k; the model selection above uses the likelihood instead).</p>",
           "<table><tr><th>model</th><th>AIC</th><th>mean R<sup>2</sup></th><th>parameters</th></tr>"]
    for name, m in sorted(models.items(), key=lambda item: item[1]["aic"]):
        err = m.get("stderr", {})
        params = ", ".join(f"{html.escape(k)} = {_fmt(v)}" + (f" &plusmn; {_fmt(err[k])}" if k in err else "")
                           + (" (at its bound)" if k in m.get("at_bounds", ()) else "") for k, v in m["params"].items())
        out.append(f"<tr><td>{html.escape(m['label'])}</td><td class='num'>{_fmt(m['aic'])}</td>"
                   f"<td class='num'>{_fmt(m['theory_r2_mean'])}</td><td>{params}</td></tr>")
    out.append("</table>")
    return out


def _steps_paragraph(runs: list[Mapping[str, Any]], simulation: Mapping[str, Any]) -> str:
    """Steps the samples' two stages used (``summary.json`` ``sample_steps``)."""
    def span(key: str) -> str:
        values = [r[key] for r in runs if r.get(key) is not None]
        if not values:
            return "?"
        lo, hi = min(values), max(values)
        return f"{lo:,}" if lo == hi else f"{lo:,}&ndash;{hi:,} (mean {sum(values) / len(values):,.0f})"

    text = (f"Damped relaxation {span('relax_steps_used')} steps, NVE stage {span('n_steps_used')} steps per sample "
            f"({len(runs)} samples).")
    if simulation.get("stop_when_converged"):
        stopped = {stage: sum(bool(r.get(f"{stage}_converged")) for r in runs) for stage in ("relax", "nve")}
        averaged = any(r.get("nve_converged") is not None for r in runs)
        text += (f" Each stage stopped when converged (<code>stop_when_converged = true</code>; at most "
                 f"{_fmt(simulation.get('relax_steps', '?'))} and {_fmt(simulation.get('n_steps', '?'))} steps): "
                 f"the relaxation's rule held for {stopped['relax']}"
                 + (f", the NVE average's for {stopped['nve']}" if averaged else "")
                 + f" of {len(runs)} samples"
                 + ("" if averaged else " (the NVE stage records the last step: no average, no rule)")
                 + "; the convergence figure shows each sample's checkpoints.")
    else:
        text += " Fixed protocol (<code>stop_when_converged = false</code>)."
    if simulation.get("wall_compression"):
        text += (f" Before the relaxation, four granular walls compressed the box by "
                 f"{100 * float(simulation['wall_compression']):.2f}% of its side in "
                 f"{_fmt(simulation.get('compression_steps', '?'))} quasi-static steps"
                 + (f", from the jamming onset (walls closed until their pressure exceeded "
                    f"{_fmt(simulation['compression_onset_pressure'])})" if simulation.get("compression_onset_pressure") else "")
                 + " (each sample's <code>compression.txt</code>: wall forces per step); the analysis keeps the "
                   "particles away from the walls, as for experimental data.")
    if simulation.get("preparation", "damped") == "quasistatic":
        text += (f" Before the relaxation, a quasistatic compression (<code>preparation = \"quasistatic\"</code>) "
                 f"from a nearest-neighbour distance of {_fmt(simulation.get('quasistatic_start', 1.0))} d to the final "
                 f"box in {_fmt(simulation.get('quasistatic_steps', '?'))} steps of "
                 f"{_fmt(simulation.get('quasistatic_relax_steps', '?'))} damped steps each.")
    return f"<p>{text}</p>"


def _selection_section(s: Mapping[str, Any]) -> list[str]:
    """Thermal or frozen: the model selection table, the thermal amplitude, the shells' crossover."""
    out = ["<h2>Thermal or frozen: model selection</h2>"]
    inputs = s.get("thermal_inputs") or {}
    ratio = s.get("thermal_amplitude_ratio")
    kT = inputs.get("kT")
    out.append(
        "<p>Thermal models (Boltzmann, harmonic: C = k<sub>B</sub>T V B (B<sup>T</sup>V B)<sup>-1</sup> B<sup>T</sup>V) use "
        f"k<sub>B</sub>T = {_fmt(kT) if kT is not None else 'unknown'} ({html.escape(str(inputs.get('kT_origin', '')))}) and "
        f"the tensor from {html.escape(str(inputs.get('tensor_origin', '')))}; frozen models are force balanced (Airy / Edwards).</p>"
    )
    if ratio is not None:
        err = s.get("thermal_amplitude_ratio_stderr")
        out.append(
            f"<p>Thermal amplitude ratio (best free amplitude of the thermal shape over the predicted one): "
            f"<b class='{_grade(abs(ratio - 1.0), 0.1, 0.25, higher_is_better=False)}'>{_fmt(ratio)}</b>"
            + (f" &plusmn; {_fmt(err)}" if err is not None else "") + " (1 for a harmonic solid at the thermostat's temperature"
            + ("" if "thermal" in str(s.get("best_family") or "") else
               "; the data are not of the thermal family, so it measures no temperature") + ").</p>"
        )
    share = s.get("theory_thermal_share")
    if share is not None:
        out.append(f"<p>Thermal share of the configured model's prediction over the band: {_fmt(share)}.</p>")
    table = s.get("model_selection")
    if not table:
        out.append(f"<p class='small'>Model selection {html.escape(str(s.get('model_selection_method', 'not run')))}.</p>")
        return out
    fams = s.get("model_families") or {}
    fam_text = ", ".join(f"{html.escape(k)}: {html.escape(v['model'])} (&Delta;AIC {_fmt(v['delta_aic'])})" for k, v in fams.items())
    out.append(
        f"<p>Best model: <b>{html.escape(str(s.get('best_model')))}</b> (family <b>{html.escape(str(s.get('best_family')))}</b>). "
        f"Best of each family: {fam_text}. &chi;<sup>2</sup> per point of the best model: "
        f"{_fmt(s.get('best_model_chi2_per_point'))} (about 1 for a model that is right; with many modes small systematic "
        "deviations, finite q a and the lattice, make even a good model exceed it: read the table first as a choice of family).</p>"
    )
    rows = []
    for e in table:
        grade = "good" if e["delta_aic"] == 0 else ("mid" if e["delta_aic"] <= 10 else "")
        share = "" if e.get("thermal_share") is None else _fmt(e["thermal_share"])
        rows.append(
            f"<tr><td class='{grade}'>{html.escape(e['model'])}</td><td>{html.escape(e.get('family', ''))}</td>"
            f"<td class='num'>{e['n_params']}</td><td class='num'>{_fmt(e.get('effective_n_params'))}</td>"
            f"<td class='num'>{_fmt(e['chi2'])}</td><td class='num'>{_fmt(e.get('chi2_per_point'))}</td>"
            f"<td class='num'>{_fmt(e['aic'])}</td><td class='num'>{_fmt(e['delta_aic'])}</td><td class='num'>{share}</td></tr>"
        )
    out.append(
        "<table><tr><th>model</th><th>family</th><th>n<sub>params</sub></th><th>k<sub>eff</sub></th><th>&chi;<sup>2</sup></th>"
        "<th>&chi;<sup>2</sup>/point</th><th>AIC</th><th>&Delta;AIC</th><th>thermal share</th></tr>" + "".join(rows) + "</table>"
    )
    out.append(f"<p class='small'>{html.escape(str(s.get('model_selection_method', '')))}.</p>")
    skipped = s.get("model_selection_not_applicable") or {}
    if skipped:
        by_reason: dict[str, list[str]] = {}
        for name, reason in skipped.items():
            by_reason.setdefault(reason, []).append(name)
        items = "".join(f"<li>{html.escape(', '.join(names))}: {html.escape(reason)}</li>" for reason, names in by_reason.items())
        out.append(f"<p class='small'>Not applicable (left out of the table):</p><ul class='small'>{items}</ul>")
    shells = s.get("amplitude_shells") or {}
    if shells:
        qc = shells.get("crossover_qa")
        out.append(
            f"<p>Amplitude per |q| shell ({html.escape(str(shells.get('model')))}): "
            + (f"falls off below a crossover q<sub>c</sub>a = {_fmt(qc)} &plusmn; {_fmt(shells.get('crossover_qa_stderr'))} (screened)."
               if qc is not None else "no significant crossover (flat within errors, as for an unscreened elastic solid, or no fall-off at low q).")
            + " See the figure amplitude_shells.</p>"
        )
    real = s.get("real_space") or {}
    if real.get("decay_exponent"):
        exps = ", ".join(f"{html.escape(k)} {_fmt(v)}" for k, v in real["decay_exponent"].items())
        out.append(f"<p>Real space: decay exponents of the angular rms of C(r) over {_fmt(real['r_range_a'][0])} a &le; r &le; "
                   f"{_fmt(real['r_range_a'][1])} a: {exps} (&minus;2 for correlations homogeneous of degree 0 in q).</p>")
    return out


#: Above this many frames the data-quality table lists the flagged frames only.
_QUALITY_ROWS = 30


def _quality_section(s: Mapping[str, Any]) -> list[str]:
    """The triage of the frames read (summary.json ``data_quality``, :mod:`stresscorr.quality`)."""
    dq = s.get("data_quality") or {}
    frames = dq.get("frames") or []
    if not frames:
        return []
    t = dq.get("totals") or {}
    given_mu = frames[0].get("mu")
    mu = (f"&mu; = {_fmt(given_mu)}" if given_mu is not None
          else f"&mu; the frame's own 99th percentile of |f<sub>t</sub>|/f<sub>n</sub> (mean {_fmt(t.get('mu_estimate_mean'))})")
    out = ["<h2>Data quality</h2>",
           f"<p>{t.get('n_frames')} frames, {t.get('n_flagged')} flagged, {t.get('n_broken')} broken"
           + (f" ({len(dq.get('skipped_frames') or [])} left out: <code>[data] bad_frames = 'skip'</code>)"
              if dq.get("skipped_frames") else "")
           + f". z: mean contacts per interior particle; rattlers: interior particles with fewer than d contacts; "
           f"slipping: |f<sub>t</sub>| &gt; &mu; f<sub>n</sub> with {mu}; outliers: |f| above the median + 10 robust "
           "standard deviations; residual: rms net force on the interior particles over the mean |f|. "
           f"Centre distances of the contacts: a median {_fmt(t.get('distance_median_mean'))} (r<sub>i</sub> + r<sub>j</sub>)."
           + (" Frames with the same positions: " + html.escape("; ".join(", ".join(map(str, g)) for g in dq["identical_frames"]))
              + "." if dq.get("identical_frames") else "") + "</p>"]
    shown = frames if len(frames) <= _QUALITY_ROWS else [f for f in frames if f.get("flagged")]

    def cell(value: Any) -> str:
        return f"<td class='num'>{'&ndash;' if value is None else _fmt(value)}</td>"

    rows = []
    for f in shown:
        grade = "bad" if f.get("broken") else ("mid" if f.get("flagged") else "")
        rows.append(
            f"<tr><td>{_fmt(f.get('frame'))}</td>"
            + "".join(cell(f.get(k)) for k in ("z", "rattlers", "tensile", "slipping", "outliers", "residual"))
            + f"<td class='{grade}'>{html.escape('; '.join(f.get('reasons') or [])) or '&ndash;'}</td></tr>")
    out.append("<table><tr><th>frame</th><th>z</th><th>rattlers</th><th>tensile</th><th>slipping</th><th>outliers</th>"
               "<th>residual</th><th>flagged</th></tr>" + "".join(rows) + "</table>")
    if len(shown) < len(frames):
        out.append(f"<p class='small'>{len(frames) - len(shown)} frames without a flag not listed (summary.json "
                   "<code>data_quality</code> has every frame).</p>")
    return out
