"""Analysing executed plans (step 3 of :mod:`travlib.plan._check`): predicted path probabilities
against observed arrivals (:func:`arrival_calibration`, statistics of :mod:`travlib.metrics`),
every attempted edge's outcome and what is at fault when paths are not calibrated
(:class:`PlanCheck`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..metrics import probability_bin, reliability_curve, wilson_interval
from ._graph import is_turn

__all__ = ["LENGTH_BANDS_M", "PlanCheck", "apply_choice_calibration", "arrival_calibration",
           "calibration_summary", "choice_calibration", "fit_path_exponent", "winners_curse"]

#: Length bands of the plan check's per-length table [m] (issue 18: under 10, 10 to 20, over 20).
LENGTH_BANDS_M = (0.0, 10.0, 20.0, math.inf)


def arrival_calibration(predicted, observed, bins: int = 10, min_count: int = 20,
                        tolerance: float = 0.1) -> pd.DataFrame:
    """Per probability bin of the predicted path probabilities: count, mean prediction, observed
    arrival rate and its 95 % Wilson interval (bins of :func:`travlib.metrics.reliability_curve`).

    ``within`` is whether ``|observed rate - mean prediction| <= tolerance`` (None for bins
    with fewer than ``min_count`` items). (Not :func:`travlib.classify.calibration_table`, which
    is a classifier's ECE before and after calibration.)
    """
    predicted = np.asarray(predicted, dtype=np.float64)
    observed = np.asarray(observed, dtype=bool)
    curve = reliability_curve(observed, predicted, n_bins=bins)
    edges = curve["edges"]
    rows = []
    for b in range(bins):
        n = int(round(curve["count"][b]))
        k = int(round(curve["positive_rate"][b] * n)) if n else 0
        lo, hi = wilson_interval(k, n)
        mean = float(curve["mean_predicted"][b]) if n else math.nan
        rate = k / n if n else math.nan
        rows.append({"bin_low": edges[b], "bin_high": edges[b + 1], "paths": n, "arrived": k,
                     "mean_predicted": mean, "arrived_rate": rate, "ci_low": float(lo), "ci_high": float(hi),
                     "within": (abs(rate - mean) <= tolerance) if n >= min_count else None})
    return pd.DataFrame(rows)


def calibration_summary(table: pd.DataFrame) -> dict:
    """``bins_judged`` (bins with enough paths), ``bins_within`` (of those, within the tolerance)
    and ``largest_gap`` (their largest |observed - predicted|, NaN if none) of an
    :func:`arrival_calibration` table."""
    judged = table[table["within"].notna()]
    gap = float(np.abs(judged["arrived_rate"] - judged["mean_predicted"]).max()) if len(judged) else math.nan
    return {"bins_judged": len(judged), "bins_within": int(judged["within"].sum()), "largest_gap": gap}


def winners_curse(chosen_p, chosen_ok, random_p, random_ok, bins: int = 10,
                  min_count: int = 20) -> pd.DataFrame:
    """The edges a planner chose against edges of the same predicted probability that nobody chose.

    ``chosen_p, chosen_ok``: predicted probability and outcome of the edges executed plans
    attempted (:meth:`PlanCheck.edge_outcomes`); ``random_p, random_ok``: the same for edges drawn
    without looking at their probability (the arrival samples of simulated runs on the same map,
    looked up in it). A planner that picks, among many edges, those the map rates highest also
    picks those it *over*-rates: then its edges succeed less often than random edges of the same
    prediction (the winner's curse). One row per bin of the predicted probability with at least
    ``min_count`` edges of either kind: counts, mean predictions and observed rates of both, and
    ``curse`` = random observed - chosen observed (positive: the planner's edges do worse).
    """
    edges = np.linspace(0.0, 1.0, bins + 1)
    rows = []
    for name, p, ok in (("chosen", chosen_p, chosen_ok), ("random", random_p, random_ok)):
        p = np.asarray(p, dtype=np.float64)
        ok = np.asarray(ok, dtype=bool)
        keep = np.isfinite(p)
        b = np.clip(np.digitize(p[keep], edges[1:-1]), 0, bins - 1)
        for i in range(bins):
            m = b == i
            rows.append({"bin_low": edges[i], "bin_high": edges[i + 1], "who": name, "edges": int(m.sum()),
                         "mean_predicted": float(p[keep][m].mean()) if m.any() else math.nan,
                         "observed": float(ok[keep][m].mean()) if m.any() else math.nan})
    long = pd.DataFrame(rows)
    wide = long.pivot_table(index=["bin_low", "bin_high"], columns="who",
                            values=["edges", "mean_predicted", "observed"], aggfunc="first")
    wide.columns = [f"{who} {what}" for what, who in wide.columns]
    wide = wide.reset_index()
    judged = (wide["chosen edges"] >= min_count) & (wide["random edges"] >= min_count)
    wide["curse"] = np.where(judged, wide["random observed"] - wide["chosen observed"], np.nan)
    return wide[(wide["chosen edges"] > 0) | (wide["random edges"] > 0)].reset_index(drop=True)


def choice_calibration(edges: pd.DataFrame, min_block: int = 50) -> dict:
    """The winner's-curse correction fitted on a planner's choices: per kind of edge (``"move"``,
    ``"turn"``), the monotone map from an edge's predicted probability to the success rate of the
    edges executed plans attempted (``edges``: :meth:`PlanCheck.edge_outcomes`), by isotonic
    regression with a Laplace estimate per block (the planning map's fit,
    :func:`travlib.classify._planning.fit_planning_calibration`). ``{kind: {"knots_p", "knots_q",
    "edges"}}``; a kind with fewer than ``2 * min_block`` attempted edges is left out (its edges keep
    their probability)."""
    from ..classify._planning import fit_planning_calibration

    out = {}
    for kind, grp in edges.groupby("kind"):
        if len(grp) >= 2 * min_block:
            kp, kq = fit_planning_calibration(grp["probability"], grp["succeeded"], min_block=min_block,
                                              one_class=True)
            out[str(kind)] = {"knots_p": kp.tolist(), "knots_q": kq.tolist(), "edges": int(len(grp))}
    return out


def apply_choice_calibration(calibration: dict, probability, turn) -> np.ndarray:
    """Edge probabilities corrected by :func:`choice_calibration` (``turn``: whether each edge is a
    rotation)."""
    p = np.asarray(probability, dtype=np.float64)
    turn = np.broadcast_to(np.asarray(turn, dtype=bool), p.shape)
    out = p.copy()
    for kind, mask in (("move", ~turn), ("turn", turn)):
        c = calibration.get(kind)
        if c is not None and mask.any():
            out[mask] = np.interp(p[mask], c["knots_p"], c["knots_q"])
    return out


def fit_path_exponent(predicted, arrived, bounds=(0.2, 2.0)) -> float:
    """The exponent ``a`` that makes ``P ** a`` the most likely arrival probability of paths predicted
    ``P`` (the product of their edges) that ``arrived`` or not (maximum likelihood, bounded).

    ``a < 1``: the paths arrive more often than the product of their edges says, as when neighbouring
    edges (which read overlapping terrain) succeed together: ``P ** a`` is the product over ``a`` times
    as many independent edges. A power of the product orders paths as the product does, so a planner's
    paths and Pareto front stay what they are; only the probability it reports changes."""
    from scipy.optimize import minimize_scalar

    logp = np.log(np.clip(np.asarray(predicted, dtype=np.float64), 1e-300, 1.0))
    y = np.asarray(arrived, dtype=bool)

    def nll(a):
        q = np.clip(np.exp(a * logp), 1e-12, 1 - 1e-12)
        return -float(np.sum(np.where(y, np.log(q), np.log1p(-q))))

    return float(minimize_scalar(nll, bounds=bounds, method="bounded").x)


def _move_start(edges: pd.DataFrame) -> np.ndarray:
    """How the robot starts each edge of :meth:`PlanCheck.edge_outcomes`: ``"from rest"`` (the path's
    first edge or one after a rotation) or ``"driving"``."""
    return np.where(edges["from_rest"], "from rest", "driving")


def _bias(edges: pd.DataFrame, by: str) -> pd.DataFrame:
    """Per group ``by`` of attempted ``edges``: count, mean prediction, observed rate, their difference."""
    out = edges.groupby(by).agg(edges=("probability", "size"), mean_predicted=("probability", "mean"),
                                observed=("succeeded", "mean"))
    out["observed - predicted"] = out["observed"] - out["mean_predicted"]
    return out


@dataclass(frozen=True, eq=False)
class PlanCheck:
    """The executed plans of :func:`check_plans` (one row per path in ``results``)."""

    results: pd.DataFrame
    meta: dict

    @property
    def valid(self) -> pd.DataFrame:
        """The results without excluded runs (physics failures)."""
        return self.results[~self.results["excluded"]]

    def _scores(self, predictor) -> np.ndarray:
        """Path probabilities of ``predictor`` in the order of :attr:`valid`: a column (e.g.
        ``min_edge_probability``), ``"recalibrated"`` (:meth:`recalibrated_predictions`),
        ``"cross_fitted"`` (:meth:`cross_fitted_predictions`) or a series indexed by ``check_id``
        (e.g. :meth:`path_exponent_predictions`)."""
        v = self.valid
        if isinstance(predictor, pd.Series):
            return predictor.reindex(v["check_id"]).to_numpy(float)
        derived = {"recalibrated": self.recalibrated_predictions,
                   "cross_fitted": self.cross_fitted_predictions}
        if predictor in derived:
            return derived[predictor]().reindex(v["check_id"]).to_numpy(float)
        return v[predictor].to_numpy(float)

    def calibration(self, predictor: str = "predicted", **kw) -> pd.DataFrame:
        """:func:`arrival_calibration` of ``predictor`` (a column, ``"recalibrated"`` or
        ``"cross_fitted"``)."""
        return arrival_calibration(self._scores(predictor), self.valid["arrived"], **kw)

    def arrival_ece(self, bins: int = 10, predictor: str = "predicted") -> float:
        """Expected calibration error of the path probabilities of ``predictor`` (as in
        :meth:`calibration`) against the arrivals (equal-width bins)."""
        from ..metrics import expected_calibration_error

        v = self.valid
        return float(expected_calibration_error(v["arrived"].to_numpy(bool), self._scores(predictor),
                                                n_bins=bins)) if len(v) else math.nan

    def calibration_by_length(self, bands_m=LENGTH_BANDS_M, predictor="predicted", **kw) -> pd.DataFrame:
        """:meth:`calibration` (of ``predictor``) per band of planned length (``length_band`` column; empty
        bands omitted)."""
        v = self.valid
        scores = pd.Series(self._scores(predictor), index=v.index)
        parts = []
        for lo, hi in zip(bands_m[:-1], bands_m[1:], strict=True):
            m = (v["length_m"] >= lo) & (v["length_m"] < hi)
            if m.any():
                t = arrival_calibration(scores[m], v.loc[m, "arrived"], **kw)
                parts.append(t[t["paths"] > 0].assign(length_band=f"{lo:g}-{hi:g} m"))
        return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()

    def edge_outcomes(self) -> pd.DataFrame:
        """Every attempted edge: ``check_id, edge, kind ("move"/"turn"), probability, succeeded,
        from_rest`` (the robot starts the edge at rest: the path's first edge, or one after a
        rotation).

        Edges before the one the robot was on when it failed succeeded, that one failed;
        all edges of an arrived path succeeded; later edges are not attempted.
        """
        rows = []
        for r in self.valid.itertuples():
            poses, probs = r.poses, r.edge_probabilities
            turn = is_turn(poses)
            last = len(probs) - 1 if r.arrived else min(int(r.edge_reached), len(probs) - 1)
            for e in range(last + 1):
                rows.append((r.check_id, e, "turn" if turn[e] else "move", float(probs[e]),
                             bool(r.arrived or e < last), bool(e == 0 or turn[e - 1])))
        return pd.DataFrame(rows, columns=["check_id", "edge", "kind", "probability", "succeeded",
                                           "from_rest"])

    def recalibrated_predictions(self, bins: int = 10) -> pd.Series:
        """Path probabilities recomputed with *observed* edge success rates (in-sample).

        Each edge's predicted probability is replaced by the success rate of the attempted
        edges of its kind (move, turn) in its probability bin (the bin's whole kind when
        the bin is empty), and a path's probability is again the product. If these paths
        are calibrated while the original ones are not, the edges' probabilities (the
        classifiers) were at fault, not the independence of the edges (the Markov
        assumption). Indexed by ``check_id``.
        """
        e = self.edge_outcomes()
        edges = np.linspace(0, 1, bins + 1)[1:-1]
        rate = {}
        for kind, grp in e.groupby("kind"):
            b = np.digitize(grp["probability"], edges)
            per_bin = grp.groupby(b)["succeeded"].mean()
            rate[kind] = np.array([per_bin.get(i, grp["succeeded"].mean()) for i in range(bins)])
        out = {}
        for r in self.valid.itertuples():
            turn = is_turn(r.poses)
            b = np.digitize(r.edge_probabilities, edges)
            p = [rate.get("turn" if t else "move", np.ones(bins))[i] for t, i in zip(turn, b, strict=True)]
            out[r.check_id] = float(np.prod(p))
        return pd.Series(out, name="recalibrated")

    def corrected_predictions(self, calibration: dict) -> pd.Series:
        """Path probabilities with every edge corrected by ``calibration`` (:func:`choice_calibration`),
        indexed by ``check_id``."""
        out = {r.check_id: float(np.prod(apply_choice_calibration(calibration, r.edge_probabilities,
                                                                  is_turn(r.poses))))
               for r in self.valid.itertuples()}
        return pd.Series(out, name="corrected", dtype=float)

    def cross_fitted_predictions(self, folds: int = 2, min_block: int = 50) -> pd.Series:
        """Out-of-sample corrected path probabilities: the plans split into ``folds`` by their position,
        each fold's paths corrected by the :func:`choice_calibration` of the other folds' attempted
        edges (so no path is scored by a map fitted on its own outcome). Indexed by ``check_id``."""
        ids = self.valid["check_id"].to_numpy()
        fold = {c: i % folds for i, c in enumerate(ids)}
        edges = self.edge_outcomes()
        parts = []
        for f in range(folds):
            fit = edges[edges["check_id"].map(fold) != f]
            part = PlanCheck(self.results[self.results["check_id"].map(fold) == f], self.meta)
            parts.append(part.corrected_predictions(choice_calibration(fit, min_block)))
        return pd.concat(parts).reindex(ids)

    def path_exponent_predictions(self, by: str | None = None, folds: int = 2) -> pd.Series:
        """Out-of-sample path probabilities ``P ** a`` (:func:`fit_path_exponent`): each group's paths get
        the exponent fitted on the other groups' paths. Groups: the values of column ``by`` (e.g. the map:
        leave one map out), else ``folds`` by position. Indexed by ``check_id``; the exponents of the
        groups are in the series' ``attrs["exponents"]``."""
        v = self.valid
        ids = v["check_id"].to_numpy()
        group = v[by].to_numpy() if by is not None else np.arange(len(v)) % folds
        out = pd.Series(np.nan, index=ids, name="path_exponent", dtype=float)
        exponents = {}
        for g in pd.unique(group):
            own = group == g
            a = fit_path_exponent(v["predicted"].to_numpy(float)[~own], v["arrived"].to_numpy(bool)[~own])
            exponents[str(g)] = a
            out[ids[own]] = v["predicted"].to_numpy(float)[own] ** a
        out.attrs["exponents"] = exponents
        return out

    def edge_bias(self) -> pd.DataFrame:
        """Per kind of edge (index ``"move"``, ``"turn"``): ``edges`` attempted, their ``mean_predicted``
        probability, the ``observed`` success rate and ``observed - predicted``."""
        return _bias(self.edge_outcomes(), "kind")

    def move_bias_by_arrival(self) -> pd.DataFrame:
        """:meth:`edge_bias` of the move edges split by how the robot starts them (index
        ``"driving"``: after a move; ``"from rest"``: the path's first edge or one after a rotation,
        the state a turn in place leaves)."""
        e = self.edge_outcomes()
        e = e[e["kind"] == "move"].assign(arrival=_move_start)
        return _bias(e, "arrival")

    def failures_by_path_bin(self, bins: int = 10) -> pd.DataFrame:
        """Where a bin of paths gains or loses its calibration: per bin of predicted path probability
        (the bins of :meth:`calibration`) and kind of edge (``turn``, ``move from rest``, ``move
        driving``), the ``attempted`` edges, the ``failed`` ones and the failures their probabilities
        predict (``expected_failures``: the sum of ``1 - p`` over the attempted edges; a robot attempts
        an edge only if the earlier ones succeeded, so under calibrated edges ``failed -
        expected_failures`` has mean 0 whatever the path). A bin whose paths arrive more often than
        predicted shows which kind of edge fails less often than its probability says there.
        Columns ``bin_low, bin_high, edge, attempted, failed, expected_failures``."""
        e = self.edge_outcomes()
        v = self.valid.set_index("check_id")["predicted"]
        edges = np.linspace(0.0, 1.0, bins + 1)
        b = probability_bin(v.reindex(e["check_id"]).to_numpy(float), bins)
        kind = np.where(e["kind"] == "turn", "turn", "move " + _move_start(e))
        e = e.assign(bin=b, edge_kind=kind, failed=~e["succeeded"], expected=1.0 - e["probability"])
        out = (e.groupby(["bin", "edge_kind"]).agg(attempted=("failed", "size"), failed=("failed", "sum"),
                                                     expected_failures=("expected", "sum"))
               .reset_index())
        out.insert(0, "bin_high", edges[out["bin"] + 1])
        out.insert(0, "bin_low", edges[out["bin"]])
        return out.drop(columns="bin").rename(columns={"edge_kind": "edge"}).astype({"failed": int})

    def verdict(self, **calibration_kw) -> dict:
        """Whether the paths are calibrated and, if not, what is at fault (chapter 8's reading).

        ``scores``: :func:`calibration_summary` of three ways to score a path, the product of the
        predicted edge probabilities (the planner's), the product of the edges' observed rates
        (:meth:`recalibrated_predictions`) and the least probable edge alone; ``met``: every judged
        bin of the first within the tolerance; ``classifiers_at_fault``: observed edge rates put a
        larger share of bins within it (then the edges' probabilities are wrong, not their
        independence); ``worst_kind``: the kind of edge of :meth:`edge_bias` furthest off;
        ``text``: the verdict in words. ``calibration_kw`` go to :func:`arrival_calibration`.
        """
        ways = {"(a) product of predicted edges": "predicted",
                "(c) product of observed edge rates": "recalibrated",
                "(d) least probable edge": "min_edge_probability"}
        scores = {name: calibration_summary(self.calibration(col, **calibration_kw))
                  for name, col in ways.items()}
        a, c = scores["(a) product of predicted edges"], scores["(c) product of observed edge rates"]
        met = a["bins_judged"] > 0 and a["bins_within"] == a["bins_judged"]
        bias = self.edge_bias()
        worst = str(bias["observed - predicted"].abs().idxmax()) if len(bias) else None
        at_fault = c["bins_within"] / max(c["bins_judged"], 1) > a["bins_within"] / max(a["bins_judged"], 1)
        if met:
            text = f"Target met: all {a['bins_judged']} judged bins within the tolerance."
        else:
            off = a["bins_judged"] - a["bins_within"]
            text = (f"Target missed: {off} of {a['bins_judged']} judged bins off by more than the tolerance "
                    f"(largest gap {a['largest_gap']:.2f}). ")
            if at_fault:
                text += (f"With observed edge rates {c['bins_within']} of {c['bins_judged']} bins are "
                         f"within it (against {a['bins_within']} of {a['bins_judged']}): the classifiers' "
                         "edge probabilities are the main fault")
            else:
                text += ("Observed edge rates do not fix it: the Markov product itself (correlated edges) "
                         "is at fault")
            if worst is not None:
                text += (f"; the most biased edges are the {worst}s (observed - predicted "
                         f"{bias.loc[worst, 'observed - predicted']:+.3f} over {bias.loc[worst, 'edges']} "
                         "attempts).")
        return {"scores": scores, "met": met, "classifiers_at_fault": bool(at_fault), "worst_kind": worst,
                "text": text}

    def failed_edges(self) -> pd.DataFrame:
        """The edge each failed path failed on: ``check_id, edge, kind, probability, outcome``."""
        e = self.edge_outcomes()
        e = e[~e["succeeded"]].drop(columns="succeeded")
        outcome = self.valid.set_index("check_id")["outcome"]
        return e.assign(outcome=outcome.reindex(e["check_id"]).to_numpy()).reset_index(drop=True)
