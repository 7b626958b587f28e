"""The 11 Dreamer-family variants of the paper: the table, and the classes made from it.

Each variant is a set of switches on :class:`~dreamer_plugin.auxiliary.config.AuxConfig` (the
paper's ``tab:variant_summary`` and the loss weights and GRL strengths of ``tab:protocol``), never
a copy of the learner (:class:`~dreamer_plugin.auxiliary.agent.AuxDreamer`). A variant is named in
one place, its row of :data:`VARIANTS`: its SB3-shaped class (a subclass of ``AuxDreamer`` that
only fixes the switches in each of its sizes), display name, report rank and actor-critic label
are made from that row; the CLI finds every class through one entry point
(``dreamer = "dreamer_plugin.variants:VARIANT_CLASSES"``), and ``cli/hyperparams/dreamer.yaml``
picks each variant's overrides by its row's columns (``when: {sem_proj: ...}``). Adding a variant
is adding its row. The table at the end of this docstring is made from the rows
(:func:`variant_table`)::

    from dreamer_plugin.variants import SemAdvAux
    model = SemAdvAux("CnnPolicy", env, seed=2)        # the paper's method, Sem+Adv-Aux
    model.learn(500_000)

The actor and critic consume their feature detached from the world model (DreamerV3's rule), so
in ``policy_sem_noloss`` ``s_t`` is the randomly initialised, untrained ``P_sem(d_t)``: nothing
anchors it, which is what that ablation tests.

Columns: A/C input, sem. proj., ctx., sem. roll., base adv., sem. adv., ctx town, RGB aug.,
lambda_sem, lambda_adv, gamma_max, context-town weight (Y = on, - = off).

"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .auxiliary.agent import AuxDreamer

# the variant classes' names are added below, once the table has made them
__all__ = [
    "VariantSpec",
    "VARIANTS",
    "variant_overrides",
    "variant_class",
    "variant_table",
    "VARIANT_CLASSES",
    "AuxDreamer",
]


@dataclass(frozen=True)
class VariantSpec:
    """The switches of one paper variant.

    Attributes:
        name: Preset name (as the CLI uses it).
        paper_name: The paper's name of the variant.
        class_name: Name of its SB3-shaped class in this module (importable:
            ``from dreamer_plugin.variants import SemAdvAux``; pickle and ``load`` find it by it).
        results_row: Its row (0 = first) in the paper's results tables (``tab:town3_compact``,
            ``tab:town4_compact``); the CLI's report lists the variants in that order.
        ac_input: Actor-critic input, ``"f"`` (f_t) or ``"s"`` (s_t).
        sem_proj: Semantic projection.
        context: Causal context branch.
        sem_rollout: Semantic rollout supervision.
        base_adv: Town adversary on f_t.
        sem_adv: Town adversary on s_t.
        ctx_town: Context-side town classification.
        rgb_aug: RGB augmentation.
        lambda_sem: Weight of L_sem.
        lambda_adv: Weight of L_adv.
        gamma_max: Maximum GRL strength.
        lambda_ctx_town: Weight of the context town loss.
    """

    name: str
    paper_name: str
    class_name: str
    results_row: int
    ac_input: str
    sem_proj: bool
    context: bool
    sem_rollout: bool
    base_adv: bool
    sem_adv: bool
    ctx_town: bool
    rgb_aug: bool
    lambda_sem: float
    lambda_adv: float
    gamma_max: float
    lambda_ctx_town: float

    def overrides(self) -> dict[str, Any]:
        """The :class:`~dreamer_plugin.auxiliary.config.AuxConfig` fields this variant sets."""
        return dict(
            ac_input=self.ac_input,
            sem_proj=self.sem_proj,
            context=self.context,
            sem_rollout=self.sem_rollout,
            adv_input="f" if self.base_adv else "s" if self.sem_adv else "none",
            ctx_town=self.ctx_town,
            augment=self.rgb_aug,
            lambda_sem=self.lambda_sem,
            lambda_adv=self.lambda_adv,
            gamma_max=self.gamma_max,
            lambda_ctx_town=self.lambda_ctx_town,
        )


#: The paper's variants, in the order of its ``tab:variant_summary``: the one place a variant is named.
# fmt: off
VARIANTS: dict[str, VariantSpec] = {v.name: v for v in (
    # name, paper name, class, results row,
    #     A/C, proj, ctx, roll, base adv, sem adv, ctx town, RGB aug, lambda_sem, lambda_adv, gamma_max, l_ctx
    VariantSpec("dreamer_std", "Dreamer-Std", "DreamerStd", 3,
                "f", False, False, False, False, False, False, False, 0.0, 0.0, 0.0, 0.0),
    VariantSpec("dreamer_aug", "Dreamer-Aug", "DreamerAug", 1,
                "f", False, False, False, False, False, False, True, 0.0, 0.0, 0.0, 0.0),
    VariantSpec("dreamer_dann", "Dreamer-DANN", "DreamerDANN", 2,
                "f", False, False, False, True, False, False, False, 0.0, 1.0, 1.0, 0.0),
    VariantSpec("sem_adv_aux", "Sem+Adv-Aux (Ours)", "SemAdvAux", 0,
                "f", True, True, True, False, True, False, False, 0.3, 1.0, 1.0, 0.0),
    VariantSpec("semsty_noloss", "SemSty-NoLoss", "SemStyNoLoss", 6,
                "f", True, True, False, False, False, False, False, 0.0, 0.0, 0.0, 0.0),
    VariantSpec("sem_rollout_aux", "Sem-Rollout-Aux", "SemRolloutAux", 4,
                "f", True, True, True, False, False, False, False, 0.3, 0.0, 0.0, 0.0),
    VariantSpec("full_aux", "Full-Aux", "FullAux", 7,
                "f", True, True, True, False, True, True, False, 0.3, 1.0, 1.0, 1.0),
    VariantSpec("sem_adv_only", "Sem-Adv-Aux", "SemAdvOnly", 5,
                "f", True, True, False, False, True, False, False, 0.0, 1.0, 1.0, 0.0),
    VariantSpec("policy_sem_noloss", "Policy-Sem-NoLoss", "PolicySemNoLoss", 8,
                "s", True, True, False, False, False, False, False, 0.0, 0.0, 0.0, 0.0),
    VariantSpec("small_grl_sem_policy", "Small-GRL Semantic Policy", "SmallGRLSemPolicy", 9,
                "s", True, True, True, False, True, True, False, 1.0, 1.0, 0.1, 1.0),
    VariantSpec("large_grl_sem_policy", "Large-GRL Semantic Policy", "LargeGRLSemPolicy", 10,
                "s", True, True, True, False, True, True, False, 1.0, 1.0, 1.0, 1.0),
)}
# fmt: on


def variant_overrides(name: str) -> dict[str, Any]:
    """The config fields of variant ``name``.

    Raises:
        ValueError: If ``name`` is not a variant (the message lists them).
    """
    if name not in VARIANTS:
        raise ValueError(f"Unknown variant {name!r}; choose one of: {', '.join(VARIANTS)}")
    return VARIANTS[name].overrides()


def _variant_sizes(name: str) -> dict[str, dict[str, Any]]:
    """:class:`AuxDreamer`'s sizes with the switches of variant ``name`` folded into each."""
    switches = variant_overrides(name)
    return {size: {**values, **switches} for size, values in AuxDreamer.sizes.items()}


def _variant_class(spec: VariantSpec) -> type[AuxDreamer]:
    """The SB3-shaped class of one variant: :class:`AuxDreamer` with the variant's switches in its sizes.

    It is a module-level class of this module under ``spec.class_name``, so pickle, SB3-style
    ``load`` and the registry find it by name.
    """
    doc = (
        f"The paper's {spec.paper_name} (variant ``{spec.name}``).\n\n"
        f"    Example: ``{spec.class_name}(\"CnnPolicy\", env, seed=2)``; takes every argument of "
        ":class:`AuxDreamer`.\n    "
    )
    attrs = dict(
        __module__=__name__,
        __qualname__=spec.class_name,
        __doc__=doc,
        variant=spec.name,
        display_name=spec.paper_name,
        ac_input=f"{spec.ac_input}_t",
        report_rank=spec.results_row,
        sem_proj=spec.sem_proj,
        sizes=_variant_sizes(spec.name),
    )
    return type(spec.class_name, (AuxDreamer,), attrs)


#: Variant name -> its SB3-shaped class (``DreamerStd``, ..., ``LargeGRLSemPolicy``): the family the
#: package registers with the CLI through its one entry point (``town_gym.algorithms``: ``dreamer``).
VARIANT_CLASSES: dict[str, type[AuxDreamer]] = {name: _variant_class(spec) for name, spec in VARIANTS.items()}
globals().update({cls.__name__: cls for cls in VARIANT_CLASSES.values()})
__all__ += [cls.__name__ for cls in VARIANT_CLASSES.values()]


def variant_class(name: str) -> type[AuxDreamer]:
    """The SB3-shaped class of variant ``name``.

    Raises:
        ValueError: If ``name`` is not a variant (the message lists them).
    """
    if name not in VARIANT_CLASSES:
        raise ValueError(f"Unknown variant {name!r}; choose one of: {', '.join(VARIANT_CLASSES)}")
    return VARIANT_CLASSES[name]


def variant_table() -> str:
    """The variants as a Markdown table, one row of :data:`VARIANTS` per line (the docstring's)."""

    def yes(on: bool) -> str:
        return "Y" if on else "-"

    def num(x: float) -> str:
        return f"{x:g}"

    head = ["name", "paper", "A/C", "proj", "ctx", "roll", "b.adv", "s.adv", "ctown", "aug"]
    head += ["l_sem", "l_adv", "g_max", "l_ctx"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for v in VARIANTS.values():
        cells = [v.name, v.paper_name, f"{v.ac_input}_t"]
        switches = (v.sem_proj, v.context, v.sem_rollout, v.base_adv, v.sem_adv, v.ctx_town, v.rgb_aug)
        cells += [yes(x) for x in switches]
        cells += [num(x) for x in (v.lambda_sem, v.lambda_adv, v.gamma_max, v.lambda_ctx_town)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


__doc__ = (__doc__ or "") + variant_table() + "\n"
