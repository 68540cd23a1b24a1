"""NEAT genomes: neat-python's genome made fast for 576 and more links, and the same genome with its links in arrays.

:class:`ObjectGenome` keeps neat-python's gene objects; :class:`GridGenome`, the NEAT learners' genome
(the ``[GridGenome]`` section of a config), keeps the link genes in numpy arrays and evolves the same
populations from one seed. Both mutate their link genes all at once (:func:`mutated_links`), with
neat-python's or MultiNEAT's rules.
"""

from __future__ import annotations

import random
import types
from typing import IO, TypeAlias

import neat
import numpy as np

from navtactic.learn.neat.distance import genome_distance

NodeArrays: TypeAlias = tuple[np.ndarray, np.ndarray, list[tuple[str, str]], np.ndarray]
"""Sorted node keys, their (bias, response, time constant), (activation, aggregation) names, their codes."""
GeneArrays: TypeAlias = tuple[np.ndarray, np.ndarray, list[tuple[str, str]], np.ndarray, np.ndarray, np.ndarray]
""":data:`NodeArrays`, then the sorted link key codes and their (weight, enabled) rows."""
LinkArrays: TypeAlias = tuple[list[tuple[int, int]], np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""Link keys, innovations, key codes, weights, enabled flags, in gene order."""


def mutated_links(w: np.ndarray, en: np.ndarray, c) -> tuple[np.ndarray, np.ndarray]:
    """The attribute mutation of link genes (weights ``w`` in gene order, changed in place, and enabled
    flags) with the draws from the genome config's generator ``c.rng``, all links at once: neat-python's
    distributions, or with ``weight_mutation = multineat`` those of :func:`multineat_weight_choice`."""
    n, rng = len(w), c.rng
    if c.weight_mutation == "multineat":
        perturb, replace = multineat_weight_choice(n, c)
        w[perturb] = np.clip(
            w[perturb] + c.weight_mutate_power * signed(rng, int(perturb.sum())), c.weight_min_value, c.weight_max_value
        )
        w[replace] = multineat_weights(rng, int(replace.sum()), c)
        return w, en  # MultiNEAT links are switched off only by add-neuron splits
    r = rng.random(n)
    perturb = r < c.weight_mutate_rate
    replace = ~perturb & (r < c.weight_mutate_rate + c.weight_replace_rate)
    w[perturb] = np.clip(
        w[perturb] + rng.normal(0.0, c.weight_mutate_power, int(perturb.sum())), c.weight_min_value, c.weight_max_value
    )
    k = int(replace.sum())
    if k:
        kind = c.weight_init_type.lower()
        if "gauss" in kind or "normal" in kind:
            w[replace] = np.clip(
                rng.normal(c.weight_init_mean, c.weight_init_stdev, k), c.weight_min_value, c.weight_max_value
            )
        else:
            lo = max(c.weight_min_value, c.weight_init_mean - 2 * c.weight_init_stdev)
            hi = min(c.weight_max_value, c.weight_init_mean + 2 * c.weight_init_stdev)
            w[replace] = rng.uniform(lo, hi, k)
    to_false = c.enabled_mutate_rate + c.enabled_rate_to_false_add
    to_true = c.enabled_mutate_rate + c.enabled_rate_to_true_add
    if to_false > 0 or to_true > 0:
        flip, coin = rng.random(n), rng.random(n)
        en = np.where(flip < np.where(en, to_false, to_true), coin < 0.5, en)
    return w, en


def signed(rng: np.random.Generator, n: int) -> np.ndarray:
    """MultiNEAT's ``RNG::RandFloatSigned``: the difference of two uniform numbers, triangular on [-1, 1]
    (standard deviation 0.41, not a uniform step's 0.58)."""
    return rng.random(n) - rng.random(n)


def multineat_weights(rng: np.random.Generator, n: int, c) -> np.ndarray:
    """New weights as MultiNEAT draws them (``RandFloatSigned() * WeightReplacementMaxPower``), around
    ``weight_init_mean`` within the initial weights' range (mean +- 2 stdev: WeightReplacementMaxPower 1.0
    for the thesis's [-1, 1]); clamped to the weight bounds."""
    return np.clip(
        c.weight_init_mean + 2.0 * c.weight_init_stdev * signed(rng, n), c.weight_min_value, c.weight_max_value
    )


def multineat_weight_choice(n: int, c) -> tuple[np.ndarray, np.ndarray]:
    """Which of ``n`` links (in gene order, the newest last) one weight mutation perturbs and which it
    replaces, as MultiNEAT's ``Genome::Mutate_LinkWeights`` of mid-2017 (the thesis's version) chose:

    - a severe mutation (probability ``weight_severe_prob``, MultiNEAT's MutateWeightsSevereProb):
      each link perturbed with 0.7, replaced with 0.2, kept with 0.1;
    - otherwise each link of the tail (index above 95% of the links) perturbed with 0.2 and replaced
      with 0.8; every other link perturbed with ``weight_mutate_rate`` (WeightMutationRate), and half of
      the links replaced with a further 0.1.

    A perturbation adds ``weight_mutate_power`` (WeightMutationMaxPower) times :func:`signed`; a replacement
    is drawn by :func:`multineat_weights`. The 0.7/0.2/0.1, 0.2/0.8 and 95% are constants in MultiNEAT's
    code."""
    rng = c.rng
    r = rng.random(n)
    if rng.random() < c.weight_severe_prob:
        perturb = r > 0.3
        return perturb, ~perturb & (r > 0.1)
    tail = np.arange(n) > int(n * 0.95)
    soft = 1.0 - c.weight_mutate_rate
    hard = np.where(rng.random(n) < 0.5, soft - 0.1, soft)
    perturb = np.where(tail, r > 0.8, r > soft)
    replace = ~perturb & np.where(tail, True, r > hard)
    return perturb, replace


class ObjectGenome(neat.DefaultGenome):
    """neat-python's genome with one Python object per gene, made faster for genomes of 576 and more
    links; the reference that :class:`GridGenome` (genes in arrays) equals run for run.

    - ``distance`` runs on cached numpy arrays of the genes instead of a Python loop per gene (same
      value up to summation order).
    - ``configure_crossover`` skips neat-python's per-gene cycle check: a child only inherits link keys
      of its fitter parent, which is acyclic, so no inherited link can close a cycle.
    - The link genes' random choices (crossover picks, the 75% disable rule, weight perturbation and
      replacement, enable flips) are drawn as numpy arrays from the genome config's ``rng`` (one
      generator per run, seeded by the trainer, its state part of every checkpoint) instead of one
      ``random.random()`` per gene: the same distributions as neat-python, other numbers. Structural
      mutations and node genes use neat-python's own code and ``random``.
    """

    _arrays: GeneArrays | None
    _links: LinkArrays | None

    @classmethod
    def parse_config(cls, param_dict: dict[str, str]) -> neat.genome.DefaultGenomeConfig:
        """neat-python's genome config plus ``output_activation`` (MultiNEAT's OutputActType): the
        activation of the four output neurons, which then never mutates; empty or absent: the output
        neurons are drawn like hidden ones (``activation_default`` / ``activation_options``). Also
        ``weight_mutation``: ``neat-python`` (default) or ``multineat`` (:func:`multineat_weight_choice`,
        with ``weight_severe_prob``, default 0.25), and ``weight_average_prob``: the share of crossovers
        whose matching links get the mean of the parents' weights (MultiNEAT's average mating, 1 -
        MultipointCrossoverRate; default 0: each link from one parent, as neat-python does). The config
        also carries ``rng``, the run's generator for the link genes (seed 0 until the trainer gives it
        its own)."""
        param_dict = dict(param_dict)
        output_activation = param_dict.pop("output_activation", "").strip()
        weight_mutation = param_dict.pop("weight_mutation", "neat-python").strip()
        severe = float(param_dict.pop("weight_severe_prob", "0.25"))  # all three checked by config._parse
        average = float(param_dict.pop("weight_average_prob", "0.0"))
        config = super().parse_config(param_dict)
        config.output_activation = output_activation or None
        config.weight_mutation, config.weight_severe_prob = weight_mutation, severe
        config.weight_average_prob = average
        config.rng = np.random.default_rng(0)
        return config

    @classmethod
    def write_config(cls, f: IO[str], config: neat.genome.DefaultGenomeConfig) -> None:
        config.save(f)
        f.write(f"output_activation       = {config.output_activation or ''}\n")
        f.write(f"weight_mutation         = {config.weight_mutation}\n")
        f.write(f"weight_severe_prob      = {config.weight_severe_prob}\n")
        f.write(f"weight_average_prob     = {config.weight_average_prob}\n")

    @staticmethod
    def create_node(config, node_id):
        node = neat.DefaultGenome.create_node(config, node_id)
        if config.output_activation and node_id in config.output_keys:
            node.activation = config.output_activation
        return node

    def changed(self) -> None:
        """Forget the cached gene arrays (after any change of the genes)."""
        self._arrays = self._links = None

    def link_arrays(self) -> LinkArrays:
        """The link genes in their dict order: keys, innovations, key codes, weights, enabled flags
        (cached until the genome changes)."""
        cached = getattr(self, "_links", None)
        if cached is None:
            genes = list(self.connections.values())
            n = len(genes)
            keys = [g.key for g in genes]
            inn = np.fromiter((g.innovation for g in genes), dtype=np.int64, count=n)
            code = np.fromiter((((a + (1 << 20)) << 40) + b for a, b in keys), dtype=np.int64, count=n)
            w = np.fromiter((g.weight for g in genes), dtype=np.float64, count=n)
            e = np.fromiter((g.enabled for g in genes), dtype=bool, count=n)
            cached = self._links = (keys, inn, code, w, e)
        return cached

    def configure_new(self, config: neat.genome.DefaultGenomeConfig) -> None:
        """neat-python's initial genome; with ``weight_mutation = multineat`` its weights are redrawn as
        MultiNEAT draws a start population's (``Randomize_LinkWeights``: :func:`multineat_weights`)."""
        self.changed()
        super().configure_new(config)
        if config.weight_mutation == "multineat" and self.connections:
            genes = list(self.connections.values())
            for gene, weight in zip(genes, multineat_weights(config.rng, len(genes), config).tolist(), strict=True):
                gene.weight = weight

    def add_connection(self, *args, **kwargs) -> None:
        self.changed()
        return super().add_connection(*args, **kwargs)

    def configure_crossover(self, genome1, genome2, config: neat.genome.DefaultGenomeConfig) -> None:
        self.changed()
        parent1, parent2 = fitter_first(genome1, genome2)
        keys, inn1, code1, w1, e1 = parent1.link_arrays()
        picks = config.rng.random((len(keys), 3))
        _, inn2, code2, w2, e2 = parent2.link_arrays()
        if parent2 is parent1 or not len(inn2):  # a clone (every pick gives the same gene), or nothing to match
            weights, enabled = w1, e1
        else:
            # the gene of parent 2 with the same innovation number, if its key is the same too
            order = np.argsort(inn2, kind="stable")
            j = order[np.minimum(np.searchsorted(inn2[order], inn1), len(inn2) - 1)]
            match = (inn2[j] == inn1) & (code2[j] == code1)
            weights = np.where(match & (picks[:, 0] <= 0.5), w2[j], w1)
            if config.weight_average_prob and config.rng.random() < config.weight_average_prob:
                weights = np.where(match, 0.5 * (w1 + w2[j]), w1)  # MultiNEAT's average mating
            enabled = np.where(match & (picks[:, 1] <= 0.5), e2[j], e1)
            enabled &= ~(match & ~(e1 & e2[j]) & (picks[:, 2] < 0.75))  # NEAT's 75% disable rule
        cls = config.connection_gene_type
        genes = [object.__new__(cls) for _ in keys]
        for gene, key, innovation, weight, on in zip(
            genes, keys, inn1.tolist(), weights.tolist(), enabled.tolist(), strict=True
        ):
            gene.key = key
            gene.innovation = innovation
            gene.weight = weight
            gene.enabled = on
        self.connections.update(zip(keys, genes, strict=True))
        for key, ng1 in parent1.nodes.items():
            ng2 = parent2.nodes.get(key)
            self.nodes[key] = ng1.copy() if ng2 is None else ng1.crossover(ng2)

    def mutate(self, config: neat.genome.DefaultGenomeConfig) -> None:
        """neat-python's structural mutations, then all link genes at once, then the node genes."""
        self.changed()
        c = config
        if c.single_structural_mutation:
            div = max(1, c.node_add_prob + c.node_delete_prob + c.conn_add_prob + c.conn_delete_prob)
            r = random.random()
            if r < c.node_add_prob / div:
                self.mutate_add_node(c)
            elif r < (c.node_add_prob + c.node_delete_prob) / div:
                self.mutate_delete_node(c)
            elif r < (c.node_add_prob + c.node_delete_prob + c.conn_add_prob) / div:
                self.mutate_add_connection(c)
            elif r < (c.node_add_prob + c.node_delete_prob + c.conn_add_prob + c.conn_delete_prob) / div:
                self.mutate_delete_connection()
        else:
            if random.random() < c.node_add_prob:
                self.mutate_add_node(c)
            if random.random() < c.node_delete_prob:
                self.mutate_delete_node(c)
            if random.random() < c.conn_add_prob:
                self.mutate_add_connection(c)
            if random.random() < c.conn_delete_prob:
                self.mutate_delete_connection()
        self.mutate_genes(c)

    def mutate_genes(self, config) -> None:
        """The attribute part of a mutation: all link genes at once, then the node genes (the output
        neurons keep ``output_activation``)."""
        self.changed()
        genes = list(self.connections.values())
        if genes:
            self._mutate_links(genes, config)
        for ng in self.nodes.values():
            ng.mutate(config)
        if config.output_activation:
            for k in config.output_keys:
                self.nodes[k].activation = config.output_activation

    def _mutate_links(self, genes: list, c) -> None:
        n = len(genes)
        w = np.fromiter((g.weight for g in genes), dtype=np.float64, count=n)
        en = np.fromiter((g.enabled for g in genes), dtype=bool, count=n)
        w, en = mutated_links(w, en, c)
        for g, v, e in zip(genes, w.tolist(), en.tolist(), strict=True):
            g.weight, g.enabled = v, e

    def arrays(self) -> GeneArrays:
        """Sorted gene keys with their values, cached until the genome changes."""
        cached = getattr(self, "_arrays", None)
        if cached is None:
            ck = sorted(self.connections)
            code = np.array([((a + (1 << 20)) << 40) + b for a, b in ck], dtype=np.int64)
            cv = np.array(
                [[self.connections[k].weight, self.connections[k].enabled] for k in ck], dtype=np.float64
            ).reshape(-1, 2)
            cached = self._arrays = (*self.node_arrays(), code, cv)
        return cached

    def node_arrays(self) -> NodeArrays:
        """Sorted node keys, their (bias, response, time constant), (activation, aggregation) names and
        codes of those names (equal names, equal codes)."""
        nk = np.fromiter(sorted(self.nodes), dtype=np.int64, count=len(self.nodes))
        nodes = [self.nodes[k] for k in nk.tolist()]
        nv = np.array([[n.bias, n.response, n.time_constant] for n in nodes], dtype=np.float64).reshape(-1, 3)
        names = [(n.activation, n.aggregation) for n in nodes]
        codes = np.array([[name_code(a), name_code(b)] for a, b in names], dtype=np.int64).reshape(-1, 2)
        return nk, nv, names, codes

    def distance(self, other: ObjectGenome, config: neat.genome.DefaultGenomeConfig) -> float:
        """``DefaultGenome.distance``'s value, the same float as its numpy form gave (compiled)."""
        nk1, nv1, _, nc1, ck1, cv1 = self.arrays()
        nk2, nv2, _, nc2, ck2, cv2 = other.arrays()
        return genome_distance(
            nk1,
            nv1,
            nc1,
            ck1,
            cv1,
            nk2,
            nv2,
            nc2,
            ck2,
            cv2,
            float(config.compatibility_weight_coefficient),
            float(config.compatibility_disjoint_coefficient),
        )


_NAME_CODES: dict[str, int] = {}


def name_code(name: str) -> int:
    """A number for an activation or aggregation name, the same for the same name in this process."""
    return _NAME_CODES.setdefault(name, len(_NAME_CODES))


def fitter_first(genome1, genome2) -> tuple:
    """neat-python's parents in crossover: the fitter one first (the second given one on a tie)."""
    return (genome1, genome2) if genome1.fitness > genome2.fitness else (genome2, genome1)


class LinkView(neat.genes.DefaultConnectionGene):
    """A link of :attr:`GridGenome.connections`: a copy, so it refuses changes (they would be lost)."""

    def __setattr__(self, name, value):
        raise AttributeError("a GridGenome's connections are a read-only view; change links through the genome")


_NO_LINKS = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros(0, bool))


class GridGenome(ObjectGenome):
    """The NEAT learners' genome: neat-python's node genes, and the link genes in numpy arrays.

    A link is a row of five arrays in neat-python's dict order (``src``, ``dst``, ``inn``, ``w``, ``en``):
    crossover, mutation, the distance and compilation are array operations, and no Python object is
    made per link. Every random number is drawn where :class:`ObjectGenome` draws it (the link genes'
    from the genome config's generator, structural choices from Python's ``random`` with the same
    sequence lengths), so from one seed both classes evolve the same populations (a test compares them
    gene by gene). ``connections`` is a read-only snapshot of gene objects for code that wants
    neat-python's view; the genome itself changes through its methods only.
    """

    def __init__(self, key):
        self.key = key
        self.nodes = {}
        self.fitness = None
        self.src, self.dst, self.inn, self.w, self.en = _NO_LINKS
        self._arrays = None

    # -- the link table --------------------------------------------------------------------------
    def link_table(self) -> tuple[np.ndarray, ...]:
        """(sources, targets, innovations, weights, enabled flags), one entry per link in gene order."""
        return self.src, self.dst, self.inn, self.w, self.en

    def set_links(self, src, dst, inn, w, en) -> None:
        self.src = np.asarray(src, dtype=np.int64)
        self.dst = np.asarray(dst, dtype=np.int64)
        self.inn = np.asarray(inn, dtype=np.int64)
        self.w = np.asarray(w, dtype=np.float64)
        self.en = np.asarray(en, dtype=bool)
        self.changed()

    def _append_gene(self, gene) -> None:
        """Add a neat-python connection gene (a new key) as the last link."""
        a, b = gene.key
        self.set_links(
            np.append(self.src, a),
            np.append(self.dst, b),
            np.append(self.inn, gene.innovation),
            np.append(self.w, gene.weight),
            np.append(self.en, bool(gene.enabled)),
        )

    def _find(self, a: int, b: int) -> int:
        hit = np.flatnonzero((self.src == a) & (self.dst == b))
        return int(hit[0]) if len(hit) else -1

    @property
    def connections(self) -> types.MappingProxyType[tuple[int, int], LinkView]:
        """neat-python's view of the links (key -> connection gene), rebuilt at each access, read-only."""
        genes = {}
        for a, b, i, w, e in zip(
            self.src.tolist(), self.dst.tolist(), self.inn.tolist(), self.w.tolist(), self.en.tolist(), strict=True
        ):
            gene = object.__new__(LinkView)
            for name, value in (("key", (a, b)), ("innovation", i), ("weight", w), ("enabled", e)):
                object.__setattr__(gene, name, value)
            genes[(a, b)] = gene
        return types.MappingProxyType(genes)

    def changed(self) -> None:
        self._arrays = None

    def size(self) -> tuple[int, int]:
        return len(self.nodes), int(self.en.sum())

    # -- creation and crossover ------------------------------------------------------------------
    def configure_new(self, config: neat.genome.DefaultGenomeConfig) -> None:
        """neat-python's initial genome (made once per genome of the first generation)."""
        ref = ObjectGenome(self.key)
        ref.configure_new(config)
        self.nodes = ref.nodes
        genes = list(ref.connections.values())
        self.set_links(
            [g.key[0] for g in genes],
            [g.key[1] for g in genes],
            [g.innovation for g in genes],
            [g.weight for g in genes],
            [bool(g.enabled) for g in genes],
        )

    def configure_crossover(self, genome1, genome2, config: neat.genome.DefaultGenomeConfig) -> None:
        parent1, parent2 = fitter_first(genome1, genome2)
        src, dst, inn1, w1, e1 = parent1.link_table()
        picks = config.rng.random((len(src), 3))
        _, dst2, inn2, w2, e2 = parent2.link_table()
        if parent2 is parent1 or not len(inn2):
            weights, enabled = w1.copy(), e1.copy()
        else:
            order = np.argsort(inn2, kind="stable")
            j = order[np.minimum(np.searchsorted(inn2[order], inn1), len(inn2) - 1)]
            match = (inn2[j] == inn1) & (parent2.src[j] == src) & (dst2[j] == dst)
            weights = np.where(match & (picks[:, 0] <= 0.5), w2[j], w1)
            if config.weight_average_prob and config.rng.random() < config.weight_average_prob:
                weights = np.where(match, 0.5 * (w1 + w2[j]), w1)  # MultiNEAT's average mating
            enabled = np.where(match & (picks[:, 1] <= 0.5), e2[j], e1)
            enabled &= ~(match & ~(e1 & e2[j]) & (picks[:, 2] < 0.75))
        self.set_links(src, dst, inn1, weights, enabled)
        for key, ng1 in parent1.nodes.items():
            ng2 = parent2.nodes.get(key)
            self.nodes[key] = ng1.copy() if ng2 is None else ng1.crossover(ng2)

    # -- mutation --------------------------------------------------------------------------------
    def mutate_genes(self, config) -> None:
        if len(self.w):
            self.w, self.en = mutated_links(self.w.copy(), self.en, config)
        self.changed()
        for ng in self.nodes.values():
            ng.mutate(config)
        if config.output_activation:
            for k in config.output_keys:
                self.nodes[k].activation = config.output_activation

    def add_connection(
        self,
        config: neat.genome.DefaultGenomeConfig,
        input_key: int,
        output_key: int,
        weight: float,
        enabled: bool,
        innovation: int | None = None,
    ) -> None:
        """``DefaultGenome.add_connection``: a new gene (its attributes drawn, then set) as the last link."""
        assert isinstance(input_key, int) and isinstance(output_key, int) and output_key >= 0
        assert isinstance(enabled, bool)
        if innovation is None:
            innovation = config.innovation_tracker.get_innovation_number(input_key, output_key, "add_connection")
        gene = config.connection_gene_type((input_key, output_key), innovation=innovation)
        gene.init_attributes(config)
        gene.weight, gene.enabled = weight, enabled
        at = self._find(input_key, output_key)
        if at < 0:
            self._append_gene(gene)
        else:  # a dict keeps a replaced key where it was
            self.w, self.en = self.w.copy(), self.en.copy()
            self.w[at], self.en[at] = gene.weight, gene.enabled
            self.changed()

    def mutate_add_node(self, config: neat.genome.DefaultGenomeConfig) -> None:
        """``DefaultGenome.mutate_add_node`` on the link table."""
        if not len(self.src):
            if config.check_structural_mutation_surer():
                self.mutate_add_connection(config)
            return
        at = random.choice(range(len(self.src)))  # neat-python: choice(list(connections.values()))
        new_node_id = config.get_new_node_key(self.nodes)
        ng = self.create_node(config, new_node_id)
        if hasattr(ng, "bias"):
            ng.bias = 0.0
        self.nodes[new_node_id] = ng
        self.en = self.en.copy()
        self.en[at] = False
        self.changed()
        i, o, weight = int(self.src[at]), int(self.dst[at]), float(self.w[at])
        in_innovation = config.innovation_tracker.get_innovation_number(i, new_node_id, "add_node_in")
        out_innovation = config.innovation_tracker.get_innovation_number(new_node_id, o, "add_node_out")
        self.add_connection(config, i, new_node_id, 1.0, True, innovation=in_innovation)
        self.add_connection(config, new_node_id, o, weight, True, innovation=out_innovation)

    def mutate_add_connection(self, config: neat.genome.DefaultGenomeConfig) -> None:
        """``DefaultGenome.mutate_add_connection`` on the link table."""
        out_node = random.choice(list(self.nodes))
        possible_inputs = list((set(self.nodes) - set(config.output_keys)) | set(config.input_keys))
        in_node = random.choice(possible_inputs)
        at = self._find(in_node, out_node)
        if at >= 0:
            if config.check_structural_mutation_surer():
                self.en = self.en.copy()
                self.en[at] = True
                self.changed()
            return
        if in_node in config.output_keys and out_node in config.output_keys:
            return
        if config.feed_forward and self._creates_cycle(in_node, out_node):
            return
        innovation = config.innovation_tracker.get_innovation_number(in_node, out_node, "add_connection")
        self._append_gene(self.create_connection(config, in_node, out_node, innovation))

    def _creates_cycle(self, i: int, o: int) -> bool:
        """``neat.graphs.creates_cycle``: whether ``i`` is reachable from ``o`` over the links (inputs are
        never a link's target, so only links between neurons are walked)."""
        if i == o:
            return True
        hidden = self.src >= 0
        succ: dict[int, list[int]] = {}
        for a, b in zip(self.src[hidden].tolist(), self.dst[hidden].tolist(), strict=True):
            succ.setdefault(a, []).append(b)
        seen, stack = {o}, [o]
        while stack:
            for b in succ.get(stack.pop(), ()):
                if b == i:
                    return True
                if b not in seen:
                    seen.add(b)
                    stack.append(b)
        return False

    def mutate_delete_node(self, config: neat.genome.DefaultGenomeConfig) -> int:
        available = [k for k in self.nodes if k not in config.output_keys]
        if not available:
            return -1
        del_key = random.choice(available)
        keep = (self.src != del_key) & (self.dst != del_key)
        self.set_links(self.src[keep], self.dst[keep], self.inn[keep], self.w[keep], self.en[keep])
        del self.nodes[del_key]
        return del_key

    def mutate_delete_connection(self) -> None:
        if len(self.src):
            keep = np.ones(len(self.src), dtype=bool)
            keep[random.choice(range(len(self.src)))] = False
            self.set_links(self.src[keep], self.dst[keep], self.inn[keep], self.w[keep], self.en[keep])

    # -- distance --------------------------------------------------------------------------------
    def arrays(self) -> GeneArrays:
        """:meth:`ObjectGenome.arrays` from the link table."""
        cached = self._arrays
        if cached is None:
            code = ((self.src + (1 << 20)) << 40) + self.dst
            order = np.argsort(code)
            cv = np.stack([self.w[order], self.en[order].astype(np.float64)], axis=1).reshape(-1, 2)
            cached = self._arrays = (*self.node_arrays(), code[order], cv)
        return cached


def enabled_links(genome) -> int:
    """How many links of a genome are enabled (either genome class)."""
    if hasattr(genome, "link_table"):
        return int(genome.en.sum())
    return sum(c.enabled for c in genome.connections.values())
