"""Draw the bird's-eye view of a town with traffic and pedestrians (the picture in docs/traffic.md).

    python examples/render_traffic_view.py --town Town03 --route R0 --steps 300 --pedestrians 60 \
        --resolution 0.15 --out docs/images/birdview_traffic_Town03.png

The route follower drives the ego for ``--steps`` steps among the traffic, then the view (forward
up, ego in green) is written as a PNG.
"""
import argparse

from PIL import Image

from town_gym.env import TownDrivingEnv
from town_gym.vehicle.follower import RouteFollower
from town_gym.views.render import overview_frame


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--town", default="Town03")
    p.add_argument("--route", default="R1")
    p.add_argument("--steps", type=int, default=200, help="steps driven before the picture")
    p.add_argument("--traffic-density", type=float, default=10.0, help="vehicles per km of lane")
    p.add_argument("--pedestrians", type=float, default=20.0, help="walkers per km of sidewalk")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", type=int, default=720, help="image side, px")
    p.add_argument("--resolution", type=float, default=0.2, help="m per px")
    p.add_argument("--out", required=True, help="PNG file to write")
    args = p.parse_args(argv)
    env = TownDrivingEnv(towns=(args.town,), observation="state", traffic_density=args.traffic_density,
                         pedestrians=args.pedestrians)
    env.reset(seed=args.seed, options={"route": args.route})
    follower = RouteFollower()
    follower.reset()
    for _ in range(args.steps):
        _, _, term, trunc, info = env.step(follower.act(env))
        if term or trunc:
            break
    Image.fromarray(overview_frame(env, args.size, args.size, args.resolution)).save(args.out)
    print(f"wrote {args.out}: {len(env.traffic.vehicles)} vehicles, "
          f"{len(env.traffic.crowd.walkers) if env.traffic.crowd else 0} pedestrians in the town")


if __name__ == "__main__":
    main()
