# %% [markdown]
# # The actuator curling: an animation
#
# The paper's six chambers on a geometrically exact strip (`paper-6-chambers-curl`): a 16 kV
# pulse at 0.5 s curls the tip through more than half a turn within hundredths of a second.
# The run is cut to 0.7 s (the pulse's rise and the curl), sampled every millisecond; `phs-blocks simulate
# paper-6-chambers-curl --animate` writes the whole run as a GIF.

# %%
import re

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import HTML
from matplotlib.animation import FuncAnimation

import phs_blocks as pb
from phs_blocks.scenario import SimulationSpec

scenario = pb.load_scenario("paper-6-chambers-curl")
scenario = scenario.replace(simulation=SimulationSpec(t_end=0.7, output_interval=0.001))
result = scenario.simulate()
shape = result.centreline * 1e3          # (time, node, xy) in mm, the clamp first
rotation = np.degrees(result["tip_rotation"])
print(result.summary())
print(f"largest tip rotation {rotation.max():.1f} degrees at t = {result.time[rotation.argmax()]:.2f} s")

# %%
# every 2 ms from just before the pulse to 0.56 s, then every 20 ms (small frames: each one is
# a PNG in the page)
frames = np.r_[np.arange(496, 560, 2), np.arange(560, result.time.size, 20)]
fig, (ax, bx) = plt.subplots(1, 2, figsize=(8, 3.4), dpi=60)
ax.set_xlim(shape[..., 0].min() - 10, shape[..., 0].max() + 10)
ax.set_ylim(shape[..., 1].min() - 10, shape[..., 1].max() + 10)
ax.set_aspect("equal")
ax.plot([0], [0], "ks")
ax.set_xlabel("x [mm]")
ax.set_ylabel("y [mm]")
line, = ax.plot([], [], "C0.-", lw=2)
bx.plot(result.time, rotation, "k", lw=1)
bx.set_xlabel("time [s]")
bx.set_ylabel("tip rotation [deg]")
marker, = bx.plot([], [], "C3o")
title = ax.set_title("")


def draw(i):
    line.set_data(shape[i, :, 0], shape[i, :, 1])
    marker.set_data([result.time[i]], [rotation[i]])
    title.set_text(f"t = {result.time[i]:.2f} s")
    return line, marker, title


animation = FuncAnimation(fig, draw, frames=frames, interval=60, blit=True)
plt.close(fig)


def offline(html: str) -> str:
    """matplotlib's player without its one external file: the Font Awesome stylesheet from a CDN
    (its buttons' icons), replaced by the same symbols as text, so the page loads offline."""
    html = re.sub(r'<link rel="stylesheet"\s+href="https://[^"]*font-awesome[^"]*">', "", html)
    glyphs = {"fast-backward": "\u21e4", "step-backward": "\u25c2", "play": "\u25b6", "pause": "\u2016",
              "step-forward": "\u25b8", "fast-forward": "\u21e5", "minus": "\u2212", "plus": "+"}
    css = "".join(f'.fa-{name}::before {{content: "{text}"; font-style: normal;}}' for name, text in glyphs.items())
    return f"<style>{css} .fa-flip-horizontal {{transform: scaleX(-1); display: inline-block;}}</style>" + html


player = offline(animation.to_jshtml(default_mode="once"))
assert "https://" not in player
HTML(player)

# %% [markdown]
# Checks against the geometry: once curled (from 0.6 s) the strip keeps its length, to the chords'
# shortening of the arc between nodes and its small axial strain (within 1 %; in the first
# hundredths of a second of the 16 kV step it stretches by a few per cent, printed below), and the tip's
# rotation column agrees with the direction of the last element's chord once curled (the
# rotation at the node differs from the chord's by about half the element's bending, a few
# degrees; during the curl the nodes' rotations lead the positions); the tip really turns past
# a quarter turn.

# %%
length = scenario.beam.length
chords = np.linalg.norm(np.diff(result.centreline, axis=1), axis=2).sum(axis=1)
curled = result.time >= 0.6
assert np.all(np.abs(chords[curled] / length - 1) < 0.01), (chords[curled].min() / length, chords[curled].max() / length)
last = result.centreline[:, -1] - result.centreline[:, -2]
chord_angle = np.degrees(np.unwrap(np.arctan2(last[:, 1], last[:, 0])))
difference = np.max(np.abs(chord_angle - rotation)[curled])
assert difference < 10.0, difference
assert rotation.max() > 90.0
print(f"chord sums {chords[curled].min() / length:.4f} to {chords[curled].max() / length:.4f} of the length once "
      f"curled ({chords.max() / length:.4f} at most during the step); "
      f"chord angle within {difference:.2f} degrees of the tip rotation")
