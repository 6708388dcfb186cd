"""GUI builders: the six folders of the page and the handles they return (labels are the on-screen text)."""

from __future__ import annotations

import dataclasses

import numpy as np
import viser
import viser.uplot

from c2g_core.hand.topology import PART_NAMES
from c2g_core.pipeline import SamplingConfig, paper_pipeline
from c2g_core.refine.selection import SELECTION_PRESETS
from c2g_viz.colors import contact_colorbar_html, state_legend_html
from c2g_viz.uploads import UPLOAD_TYPES, UPLOAD_UNITS

MODES: dict[str, str] = {"PAP": "pap", "global": "global", "none": "none"}
"""'Mode' dropdown label -> refinement mode of ``GraspEngine.refine``."""
BEST_HYPOTHESIS = "GraspNet's pick"
"""'GraspNet hand' choice: the hypothesis GraspNet itself returns (lowest consistency + penetration)."""
NO_RESULTS = "*Make best grasps runs c2g generate's default pipeline on this object.*"
CHECK_HINT = "*Check grasp measures the shown hand (the refined one at this iteration when it is shown).*"
_PART_STROKES = ("#7f7f7f", "#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd")
_LOSS_STROKES = ("#111111", "#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2")


@dataclasses.dataclass(frozen=True)
class PanelDefaults:
    """Initial values of the controls."""

    bundled_objects: tuple[str, ...]
    object_name: str
    seed_a: int = 0
    seed_b: int = 1
    refine_steps: int = 200
    hand_in_object_weight: float = 0.0
    selection_rule: str = "paper"
    gif_frames: int = 24
    best_grasps: int = 8
    best_hint: str = "The grasps c2g generate makes by default"


@dataclasses.dataclass
class ControlPanel:
    """Every GUI handle of one session."""

    gui_bundled: viser.GuiDropdownHandle
    gui_upload: viser.GuiUploadButtonHandle
    gui_upload_units: viser.GuiDropdownHandle
    gui_object_info: viser.GuiMarkdownHandle
    gui_reset_view: viser.GuiButtonHandle
    gui_sample_a: viser.GuiButtonHandle
    gui_sample_b: viser.GuiButtonHandle
    gui_seed_a: viser.GuiNumberHandle
    gui_seed_b: viser.GuiNumberHandle
    gui_alpha: viser.GuiSliderHandle
    gui_interp: viser.GuiDropdownHandle
    gui_colorbar: viser.GuiHtmlHandle
    gui_show_points: viser.GuiCheckboxHandle
    gui_show_raw: viser.GuiCheckboxHandle
    gui_show_refined: viser.GuiCheckboxHandle
    gui_translucent: viser.GuiCheckboxHandle
    gui_grasp_info: viser.GuiMarkdownHandle
    gui_mode: viser.GuiDropdownHandle
    gui_steps: viser.GuiNumberHandle
    gui_rule: viser.GuiDropdownHandle
    gui_finger_min: viser.GuiNumberHandle
    gui_palm_min: viser.GuiNumberHandle
    gui_hand_weight: viser.GuiNumberHandle
    gui_run: viser.GuiButtonHandle
    gui_compare: viser.GuiButtonHandle
    gui_iteration: viser.GuiSliderHandle
    gui_play: viser.GuiButtonHandle
    gui_highlight: viser.GuiCheckboxHandle
    gui_legend: viser.GuiHtmlHandle
    gui_parts_text: viser.GuiMarkdownHandle
    gui_loss_plot: viser.GuiUplotHandle
    gui_part_plot: viser.GuiUplotHandle
    gui_check: viser.GuiButtonHandle
    gui_check_text: viser.GuiMarkdownHandle
    gui_gif_frames: viser.GuiNumberHandle
    gui_export_gif: viser.GuiButtonHandle
    gui_export_grasp: viser.GuiButtonHandle
    gui_best_count: viser.GuiNumberHandle
    gui_make_best: viser.GuiButtonHandle
    gui_result: viser.GuiSliderHandle
    gui_show_result: viser.GuiCheckboxHandle
    gui_result_info: viser.GuiMarkdownHandle
    gui_directions: tuple[viser.GuiSliderHandle, ...] = ()
    gui_hypothesis: viser.GuiDropdownHandle | None = None

    @property
    def mode(self) -> str:
        return MODES[str(self.gui_mode.value)]


PLOT_SCALES = {"x": viser.uplot.Scale(time=False, auto=True), "y": viser.uplot.Scale(auto=True)}
"""Both plots: the x axis counts iterations (uPlot would read it as Unix time otherwise), the y axis is linear."""


def _empty_plot(gui: viser.GuiApi, title: str, names: tuple[str, ...], strokes: tuple[str, ...], y_label: str):
    x = np.array([0.0, 1.0])
    series = (viser.uplot.Series(label="iteration"),) + tuple(
        viser.uplot.Series(label=n, stroke=s, width=1.5) for n, s in zip(names, strokes)
    )
    axes = (viser.uplot.Axis(label="iteration"), viser.uplot.Axis(label=y_label))
    return gui.add_uplot(data=(x,) + tuple(np.zeros(2) for _ in names), series=series, title=title,
                         scales=PLOT_SCALES, axes=axes, aspect=1.6)  # fmt: skip


def make_loss_plot(gui: viser.GuiApi, names: tuple[str, ...]) -> viser.GuiUplotHandle:
    """The 'Loss terms' plot for these loss names: log10 of each term, so the ticks read as plain numbers."""
    return _empty_plot(gui, "Loss terms", names, _LOSS_STROKES, y_label="log10 loss")


def make_control_panel(gui: viser.GuiApi, d: PanelDefaults, num_results: int = 0, num_directions: int = 0,
                       num_hypotheses: int = 1) -> ControlPanel:  # fmt: skip
    """Build the folders "Object", "Contact latent", "Grasp", "Refinement", "Results", "Check" and "Export" ("Results"
    first when a `c2g generate` folder was opened: ``num_results`` grasps)."""
    if num_results:
        gui_best_count, gui_make_best, gui_result, gui_show_result, gui_result_info = _results_folder(
            gui, d, num_results)  # fmt: skip
    with gui.add_folder("Object"):
        options = d.bundled_objects if d.object_name in d.bundled_objects else (d.object_name, *d.bundled_objects)
        gui_bundled = gui.add_dropdown("Bundled object", options=options, initial_value=d.object_name)
        gui_upload = gui.add_upload_button("Load object", icon=viser.Icon.UPLOAD, mime_type=",".join(UPLOAD_TYPES),
                                           hint="A mesh from your disk: " + " ".join(UPLOAD_TYPES))  # fmt: skip
        gui_upload_units = gui.add_dropdown("Units", options=UPLOAD_UNITS, initial_value="auto",
                                            hint="Units of the next loaded file (auto: metres, refusing sizes outside "
                                                 "1 cm … 1 m with the units that fit)")  # fmt: skip
        gui_object_info = gui.add_markdown("")
        gui_reset_view = gui.add_button("Reset view", icon=viser.Icon.FOCUS_CENTERED,
                                        hint="Look at the object again (it fills half the view's height)")
    with gui.add_folder("Contact latent"):
        gui_sample_a = gui.add_button("Sample A", hint="New z_A ~ N(0, I) with a fresh seed")
        gui_seed_a = gui.add_number("Seed A", initial_value=d.seed_a, step=1)
        gui_sample_b = gui.add_button("Sample B", hint="New z_B ~ N(0, I) with a fresh seed")
        gui_seed_b = gui.add_number("Seed B", initial_value=d.seed_b, step=1)
        gui_alpha = gui.add_slider("A → B", min=0.0, max=1.0, step=0.01, initial_value=0.0)
        gui_interp = gui.add_dropdown("Interpolation", options=("linear", "slerp"), initial_value="linear")
        gui_directions = tuple(
            gui.add_slider(f"PC{i + 1} (σ)", min=-3.0, max=3.0, step=0.1, initial_value=0.0,
                           hint=f"Move z along the {i + 1}. principal direction of the training maps' latent codes, "
                                "in standard deviations of those codes")  # fmt: skip
            for i in range(num_directions)
        )
        gui_colorbar = gui.add_html(contact_colorbar_html())
        gui_show_points = gui.add_checkbox("Contact points", initial_value=False,
                                           hint="Also draw the sampled object points the contact map lives on")
    with gui.add_folder("Grasp"):
        gui_show_raw = gui.add_checkbox("GraspNet hand", initial_value=True, hint="The raw GraspNet output")
        gui_show_refined = gui.add_checkbox("Refined hand", initial_value=True,
                                            hint="The refinement result at the current 'Iteration'")  # fmt: skip
        gui_translucent = gui.add_checkbox("Translucent", initial_value=False)
        gui_hypothesis = None
        if num_hypotheses > 1:  # a GraspNet with several hands per map (GraspNetConfig.hypotheses)
            gui_hypothesis = gui.add_dropdown(
                "GraspNet hand", options=(BEST_HYPOTHESIS, *(f"hypothesis {m + 1}" for m in range(num_hypotheses))),
                initial_value=BEST_HYPOTHESIS, hint="Which of GraspNet's hands for this map to show and refine",
            )  # fmt: skip
        gui_grasp_info = gui.add_markdown("")
    with gui.add_folder("Refinement"):
        gui_mode = gui.add_dropdown("Mode", options=tuple(MODES), initial_value="PAP")
        gui_steps = gui.add_number("Steps", initial_value=d.refine_steps, min=1, max=2000, step=1)
        gui_rule = gui.add_dropdown("Selection rule", options=tuple(SELECTION_PRESETS),
                                    initial_value=d.selection_rule,
                                    hint=" · ".join(f"{k}: {v[0]}" for k, v in SELECTION_PRESETS.items()))
        rule = SELECTION_PRESETS[d.selection_rule][1]
        gui_finger_min = gui.add_number("Finger threshold", initial_value=rule.finger_min, min=1, max=2000, step=1,
                                        hint="PAP frees a finger with at least this many vertices inside the object "
                                             "(set by the rule; edit to try others)")  # fmt: skip
        gui_palm_min = gui.add_number("Palm threshold", initial_value=rule.palm_min, min=1, max=2000, step=1,
                                      hint="PAP frees every block when at least this many palm vertices are inside "
                                           "the object")  # fmt: skip
        gui_hand_weight = gui.add_number("Hand-in-object weight", initial_value=d.hand_in_object_weight, min=0.0,
                                         max=1000.0, step=1.0,
                                         hint="Weight of the hand vertices inside the object (not in the paper's "
                                              "loss; 0 = the paper's, as c2g generate)")  # fmt: skip
        gui_run = gui.add_button("Run refinement", icon=viser.Icon.PLAYER_TRACK_NEXT)
        gui_compare = gui.add_button("Compare PAP and global", icon=viser.Icon.ARROWS_DIFF,
                                     hint="Refine the same hand with PAP and with global optimisation; Iteration "
                                          "scrubs both (global: the lilac hand)")  # fmt: skip
        gui_iteration = gui.add_slider("Iteration", min=0, max=max(1, d.refine_steps), step=1, initial_value=0,
                                       disabled=True)  # fmt: skip
        gui_play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, disabled=True)
        gui_highlight = gui.add_checkbox("Highlight penetrating fingers", initial_value=True,
                                         hint="Red: penetrating · orange: being optimised · grey: frozen")  # fmt: skip
        gui_legend = gui.add_html(state_legend_html())
        gui_parts_text = gui.add_markdown("*Run refinement to see which parts PAP selects.*")
        gui_loss_plot = make_loss_plot(gui, ("total",))
        gui_part_plot = _empty_plot(gui, "Penetrating vertices per part", PART_NAMES, _PART_STROKES,
                                    y_label="vertices")
    if not num_results:
        gui_best_count, gui_make_best, gui_result, gui_show_result, gui_result_info = _results_folder(gui, d, 0)
    with gui.add_folder("Check"):
        gui_check = gui.add_button("Check grasp", icon=viser.Icon.HAND_GRAB,
                                   hint="Penetration, contact and the paper's pybullet simulation of the shown hand")
        gui_check_text = gui.add_markdown(CHECK_HINT)
    with gui.add_folder("Export"):
        gui_gif_frames = gui.add_number("GIF frames", initial_value=d.gif_frames, min=2, max=120, step=1)
        gui_export_gif = gui.add_button("Export GIF", icon=viser.Icon.MOVIE, hint="The A → B interpolation")
        gui_export_grasp = gui.add_button("Export grasp", icon=viser.Icon.DOWNLOAD,
                                          hint="hand.ply + scene.glb + grasp.npz (zip)")  # fmt: skip
    return ControlPanel(**{k: v for k, v in locals().items() if k.startswith("gui_")})


def best_grasps_hint(sampling: SamplingConfig) -> str:
    """The "Make best grasps" hint: what the pipeline of ``sampling`` does and what it costs."""
    m = sampling.candidates
    if sampling == paper_pipeline(sampling):
        return "The paper's pipeline, as c2g generate --paper: one PAP hand per sampled contact map"
    codes = {"training-codes": "codes of training maps", "neighbours": "codes of similar training objects",
             "learned": "codes of the learned prior",
             "auto": "codes of similar training objects"}.get(sampling.prior)  # fmt: skip
    extras = [text for text in (codes, "PAP that keeps the contacts" if sampling.refine.w_touch > 0 else None) if text]
    made = " (" + ", ".join(extras) + ")" if extras else ""
    if m == 1:
        return f"One PAP hand per sampled contact map{made}"
    how = (f"ranked in simulation where pybullet is installed ({sampling.rank_runs} runs per hand)"
           if sampling.rank_by != "proxy" else "ranked by penetration and grip, without simulation")
    return (f"c2g generate's pipeline: {m} PAP hands per grasp{made}, {how}, the K best kept; about 5 s per grasp "
            "on a 2-core CPU")


def _results_folder(gui: viser.GuiApi, d: PanelDefaults, num_results: int) -> tuple:
    """The "Results" folder: "Make best grasps" (c2g generate's default pipeline) and the finished grasps, one at a
    time."""
    with gui.add_folder("Results"):
        count = gui.add_number("Grasps", initial_value=d.best_grasps, min=1, max=32, step=1,
                               hint="How many grasps Make best grasps returns (K)")  # fmt: skip
        make = gui.add_button("Make best grasps", icon=viser.Icon.SPARKLES, hint=d.best_hint)
        result = gui.add_slider("Result grasp", min=0, max=max(1, num_results - 1), step=1, initial_value=0,
                                disabled=num_results <= 1)  # fmt: skip
        show = gui.add_checkbox("Show result", initial_value=True,
                                hint="Draw the chosen grasp (green); Check grasp measures it while it is shown")
        info = gui.add_markdown("" if num_results else NO_RESULTS)
    return count, make, result, show, info
