"""Render a synthesized throw to a video: LWR on the 0.5 m joint-space library, executed
in BasketThrow-v0, filmed by the side camera (headless with MUJOCO_GL=egl; the plots
extra). The video is written atomically (a temporary file beside it, then renamed).

    basket-throw render --basket 3.2 1.1 --out throw.mp4

(``python scripts/render_throw.py`` takes the same flags.)
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``basket-throw render``."""
    parser.add_argument(
        "--basket",
        nargs=2,
        type=float,
        default=(3.2, 1.1),
        metavar=("X", "Z"),
        help="basket rim centre (m)",
    )
    parser.add_argument(
        "--grid",
        type=float,
        default=0.5,
        choices=(1.0, 0.5, 0.25),
        help="training-grid spacing of the library (m)",
    )
    parser.add_argument(
        "--out", type=Path, default=Path("throw.mp4"), help="output video (.mp4 or .gif)"
    )
    parser.add_argument("--width", type=int, default=640, help="video width (pixels)")
    parser.add_argument("--height", type=int, default=480, help="video height (pixels)")


def run(args: argparse.Namespace) -> int:
    """Synthesize, execute and write the video; return the exit code."""
    from baselines.extras import require

    require("plots", needed_for="writing the video")
    os.environ.setdefault("MUJOCO_GL", "egl")
    import gymnasium as gym
    import imageio.v2 as imageio

    import throw_env  # noqa: F401  (registers the envs)
    from baselines.outputs import atomic_path
    from synthesis.lwr import LWRSynthesizer
    from throw_env.demos import make_library

    synth = LWRSynthesizer().fit(make_library(grid=args.grid, space="joint"))
    env = gym.make(
        "BasketThrow-v0",
        knots=synth.knots,
        render_mode="rgb_array_list",
        width=args.width,
        height=args.height,
    )
    obs, _ = env.reset(options={"basket": args.basket})
    *_, info = env.step(env.unwrapped.codec.encode(synth.synthesize(obs)))
    frames = env.render()
    env.close()
    fps = env.metadata["render_fps"]
    if args.out.suffix.lower() == ".gif":
        with atomic_path(args.out) as tmp:
            imageio.mimsave(tmp, frames, duration=1000 / fps, loop=0)
    else:
        try:
            with atomic_path(args.out) as tmp:
                imageio.mimsave(tmp, frames, fps=fps, macro_block_size=1)
        except ValueError:  # no video backend installed
            gif = args.out.with_suffix(".gif")
            print(f"no mp4 writer (pip install imageio[ffmpeg]); writing {gif} instead")
            with atomic_path(gif) as tmp:
                imageio.mimsave(tmp, frames, duration=1000 / fps, loop=0)
            args.out = gif
    print(
        f"basket {tuple(args.basket)} m: error {100 * info['error_m']:.2f} cm, "
        f"success {info['is_success']}; {len(frames)} frames written to {args.out}"
    )
    return 0
