"""Block diagrams of the flight control system, drawn with matplotlib (thesis Figs. 8 and 19).

Each function draws on a fresh figure (or a given ``Axes``) and returns the figure; the blocks,
signals and analysis points carry the names used by :mod:`ghame_lib.fcs` and
:mod:`ghame_lib.robust.loops` (``r``, ``d_i``, ``d_o``, ``u`` = :math:`\\delta_{e,cmd}`, ``n_z``, ``q``).

Example
-------
>>> import matplotlib
>>> matplotlib.use("Agg")
>>> from ghame_lib import diagrams
>>> fig = diagrams.fcs_layout()
>>> len(fig.axes)
1
"""

from __future__ import annotations

__all__ = ["fcs_layout", "nonlinear_fcs"]

_BLUE, _GREY, _GREEN, _ORANGE = "#cfe0f5", "#dddddd", "#cdebc5", "#f6d7a7"


class _Canvas:
    def __init__(self, ax):
        self.ax = ax

    def block(self, x, y, text, w=1.0, h=0.7, color=_BLUE, fs=11):
        from matplotlib.patches import FancyBboxPatch

        self.ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.02",
                                         fc=color, ec="k", lw=1.1, zorder=2))
        self.ax.text(x, y, text, ha="center", va="center", fontsize=fs, zorder=3)

    def junction(self, x, y, signs="", r=0.17):
        from matplotlib.patches import Circle

        self.ax.add_patch(Circle((x, y), r, fc="white", ec="k", lw=1.1, zorder=2))
        for pos, s in zip(("w", "s", "n"), signs):
            if s == " ":
                continue
            dx, dy = {"w": (-0.3, 0.16), "s": (0.16, -0.3), "n": (0.16, 0.3)}[pos]
            self.ax.text(x + dx, y + dy, s, ha="center", va="center", fontsize=11)

    def arrow(self, *pts, label=None, at=0.5, above=True, fs=10.5):
        xs, ys = zip(*pts)
        self.ax.plot(xs[:-1] + (xs[-1],), ys, color="k", lw=1.1, zorder=1)
        self.ax.annotate("", xy=pts[-1], xytext=pts[-2],
                         arrowprops=dict(arrowstyle="-|>", color="k", lw=1.1, shrinkA=0, shrinkB=0), zorder=1)
        if label:
            (x0, y0), (x1, y1) = pts[0], pts[1]
            self.ax.text(x0 + at * (x1 - x0), y0 + at * (y1 - y0) + (0.2 if above else -0.22), label,
                         ha="center", va="bottom" if above else "top", fontsize=fs)

    def point(self, x, y, name, dx=0.0, dy=0.45):
        """An analysis point: an orange marker and its name."""
        self.ax.plot([x], [y], marker="D", ms=6, color="tab:orange", mec="k", zorder=4)
        self.ax.text(x + dx, y + dy, name, ha="center", va="center", fontsize=10, color="tab:orange",
                     fontweight="bold")

    def source(self, x, y, text):
        self.block(x, y, text, w=0.6, h=0.5, color=_GREEN, fs=11)


def _axes(ax, width, height, xlim, ylim):
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(width, height))
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.axis("off")
    return ax.figure, ax


def fcs_layout(ax=None):
    """The short-period FCS of the design (thesis Fig. 8) with its analysis points.

    ``C_ff`` (prefilter) shapes the reference, ``C_i`` with the integrator acts on the error
    ``r' - n_z``, ``C_q`` feeds back the pitch rate; ``d_i`` enters at the actuator input,
    ``d_o`` on the measured load factor.
    """
    fig, ax = _axes(ax, 9.0, 3.3, (-0.6, 16.2), (-2.4, 2.1))
    c = _Canvas(ax)
    y = 0.6
    c.source(0.0, y, "$r$")
    c.block(1.6, y, "$C_{ff}(s)$")
    c.junction(3.1, y, "+-")
    c.block(4.4, y, "$\\frac{1}{s}$", w=0.7)
    c.block(5.9, y, "$C_i(s)$")
    c.junction(7.3, y, "+-")
    c.junction(8.6, y, "+ +")
    c.source(8.6, 1.75, "$d_i$")
    c.block(10.0, y, "$G_a(s)$", color=_GREY)
    c.block(12.0, y, "$G_{sp}(s)$", color=_GREY, w=1.2)
    c.junction(14.1, y, "+ +")
    c.source(14.1, 1.75, "$d_o$")
    c.arrow((0.3, y), (1.1, y))
    c.arrow((2.1, y), (2.93, y))
    c.arrow((3.27, y), (4.05, y), label="$e$")
    c.arrow((4.75, y), (5.4, y))
    c.arrow((6.4, y), (7.13, y))
    c.arrow((7.47, y), (8.43, y), label="$\\delta_{e,cmd}$", at=0.45)
    c.arrow((8.6, 1.5), (8.6, y + 0.17))
    c.arrow((8.77, y), (9.5, y))
    c.arrow((10.5, y), (11.4, y), label="$\\delta_e$")
    c.arrow((12.6, y), (13.93, y), label="$n_z$")
    c.arrow((14.1, 1.5), (14.1, y + 0.17))
    c.arrow((14.27, y), (15.9, y), label="$y_{n_z}$", at=0.6)
    # feedbacks: n_z to the error junction, q through C_q
    c.arrow((15.2, y), (15.2, -1.9), (3.1, -1.9), (3.1, y - 0.17))
    c.block(9.8, -0.9, "$C_q$", w=0.8, h=0.6)
    c.arrow((12.0, y - 0.35), (12.0, -0.9), (10.2, -0.9), label="$q$", at=0.3, above=False)
    c.arrow((9.4, -0.9), (7.3, -0.9), (7.3, y - 0.17))
    for x, name in ((0.7, "$r$"), (8.0, "$u$"), (15.2, "$n_z$")):
        c.point(x, y, name, dy=-0.5)
    for x, name in ((8.6, "$d_i$"), (14.1, "$d_o$")):
        c.point(x, 1.2, name, dx=0.5, dy=0.0)
    ax.text(8.0, -2.3, "blue: tuned blocks (Eq. 25)   grey: actuator and uncertain airframe   "
            "orange: analysis points", ha="center", va="bottom", fontsize=9, color="0.3")
    return fig


def nonlinear_fcs(ax=None):
    """The FCS as it runs in the nonlinear model (thesis Fig. 19).

    The integrator is moved past the junction with ``C_q`` so that it can be initialised with
    the trim deflection; the pitch rate is therefore differentiated (a discrete derivative,
    sampled at 0.01 s) before ``C_q``, and the command is limited before it goes to both elevon
    actuators; the input disturbance ``d_i`` is added to the elevon deflections after the
    actuators and ``d_o`` to the measured load factor (thesis Fig. 18).
    """
    fig, ax = _axes(ax, 9.0, 3.5, (-0.6, 16.4), (-2.6, 2.2))
    c = _Canvas(ax)
    y = 0.6
    c.source(0.0, y, "$r$")
    c.block(1.5, y, "$C_{ff}(s)$")
    c.junction(2.9, y, "+-")
    c.block(4.2, y, "$C_i(s)$")
    c.junction(5.6, y, "+-")
    c.block(6.9, y, "$\\frac{1}{s}$\n$\\delta_{e,trim}$", w=1.0, h=0.9, fs=10)
    c.block(8.5, y, "limit\n$\\pm 20^\\circ$", w=1.0, h=0.9, color=_ORANGE, fs=10)
    c.block(10.2, y, "elevon\nactuators", w=1.3, h=0.9, color=_GREY, fs=10)
    c.junction(11.7, y, "+ +")
    c.source(11.7, 1.8, "$d_i$")
    c.block(13.3, y, "6-DoF\nGHAME", w=1.3, h=0.9, color=_GREY, fs=10)
    c.junction(15.0, y, "+ +")
    c.source(15.0, 1.8, "$d_o$")
    c.arrow((0.3, y), (1.0, y))
    c.arrow((2.0, y), (2.73, y))
    c.arrow((3.07, y), (3.7, y))
    c.arrow((4.7, y), (5.43, y))
    c.arrow((5.77, y), (6.4, y))
    c.arrow((7.4, y), (8.0, y))
    c.arrow((9.0, y), (9.55, y))
    c.arrow((10.85, y), (11.53, y))
    c.arrow((11.7, 1.55), (11.7, y + 0.17))
    c.arrow((11.87, y), (12.65, y))
    c.arrow((13.95, y), (14.83, y), label="$n_z$", at=0.4)
    c.arrow((15.0, 1.55), (15.0, y + 0.17))
    c.arrow((15.17, y), (16.2, y))
    c.arrow((15.7, y), (15.7, -2.1), (2.9, -2.1), (2.9, y - 0.17))
    c.block(9.4, -1.0, "$\\frac{z - 1}{T_s z}$", w=1.1, h=0.75, fs=10)
    c.block(7.2, -1.0, "$C_q$", w=0.8, h=0.6)
    c.arrow((13.3, y - 0.45), (13.3, -1.0), (9.95, -1.0), label="$q$", at=0.3, above=False)
    c.arrow((8.85, -1.0), (7.6, -1.0))
    c.arrow((6.8, -1.0), (5.6, -1.0), (5.6, y - 0.17))
    ax.text(8.0, -2.5, "the derivative of $q$ (sampled at $T_s$ = 0.01 s) lets the integrator start at the "
            "trim deflection", ha="center", va="bottom", fontsize=9, color="0.3")
    return fig
