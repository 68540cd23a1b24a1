"""NEAT configuration for the grid task: loading and checking a neat-python file, and our MultiNEAT pieces.

neat-python has no dynamic compatibility threshold, no age-dependent species fitness and no
crossover or mutation rates per baby; MultiNEAT (the thesis's library, Appendix B) has. Two classes
here add them: :class:`DynamicSpeciesSet` and :class:`ThesisReproduction`. A third,
:class:`GridGenome`, is neat-python's genome made fast for 576 and more links. The shipped
``thesis.cfg`` documents each MultiNEAT parameter and what it maps to.
"""

from __future__ import annotations

import configparser
import copy
import functools
import itertools
import math
import random
import tempfile
import types
from importlib import resources
from pathlib import Path

import neat
import numpy as np
from neat.config import ConfigParameter, DefaultClassConfig
from neat.math_util import mean

from navtactic.errors import NavtacticError
from navtactic.learn.neat.distance import genome_distance
from navtactic.learn.runscope import RunRandom


class DynamicSpeciesSet(neat.DefaultSpeciesSet):
    """Speciation whose threshold moves to keep the number of species in a range (MultiNEAT's
    DynamicCompatibility with MinSpecies, MaxSpecies, CompatTresholdModifier, MinCompatTreshold)."""

    @classmethod
    def parse_config(cls, param_dict):
        return DefaultClassConfig(
            param_dict,
            [
                ConfigParameter("compatibility_threshold", float),
                ConfigParameter("min_species", int),
                ConfigParameter("max_species", int),
                ConfigParameter("threshold_modifier", float),
                ConfigParameter("min_threshold", float),
                ConfigParameter("matrix_distances", bool, False),
            ],
            "DynamicSpeciesSet",
        )

    def __init__(self, config, reporters):
        super().__init__(config, reporters)
        self.threshold = config.compatibility_threshold

    def speciate(self, config, population, generation):
        """Speciate at the current threshold, then move the threshold by one step (MultiNEAT). Where the
        population splits into so many species that neat-python's reproduction cannot give each two
        members (more than twice MaxSpecies), the threshold is raised and the split redone (ours)."""
        c = self.species_set_config
        saved = {sid: copy.copy(s) for sid, s in self.species.items()}
        next_id = next(self.indexer)
        if c.matrix_distances:
            distances = DistanceMatrix(
                [s.representative for s in saved.values()] + list(population.values()), config.genome_config
            )
        else:
            distances = neat.species.GenomeDistanceCache(config.genome_config)
        while True:
            self.indexer = itertools.count(next_id)
            self.species = {sid: copy.copy(s) for sid, s in saved.items()}
            c.compatibility_threshold = self.threshold
            self._speciate_once(population, generation, self.threshold, distances)
            if len(self.species) <= min(2 * c.max_species, len(population) // 3):
                break
            self.threshold += c.threshold_modifier
        if len(self.species) < c.min_species:
            self.threshold = max(c.min_threshold, self.threshold - c.threshold_modifier)
        elif len(self.species) > c.max_species:
            self.threshold += c.threshold_modifier

    def _speciate_once(self, population, generation, threshold, distances) -> None:
        """neat-python's ``DefaultSpeciesSet.speciate`` with a given threshold and a distance cache
        shared by the retries."""
        unspeciated = sorted(population)
        representatives, members = {}, {}
        for sid in sorted(self.species):
            s = self.species[sid]
            _, rep = min(((distances(s.representative, population[g]), g) for g in unspeciated), key=lambda x: x[0])
            representatives[sid], members[sid] = rep, [rep]
            unspeciated.remove(rep)
        for gid in unspeciated:
            g = population[gid]
            candidates = [(distances(population[rid], g), sid) for sid, rid in representatives.items()]
            candidates = [x for x in candidates if x[0] < threshold]
            if candidates:
                members[min(candidates, key=lambda x: x[0])[1]].append(gid)
            else:
                sid = next(self.indexer)
                representatives[sid], members[sid] = gid, [gid]
        self.genome_to_species = {}
        for sid in sorted(representatives):
            s = self.species.get(sid)
            if s is None:
                s = self.species[sid] = neat.species.Species(sid, generation)
            for gid in members[sid]:
                self.genome_to_species[gid] = sid
            s.update(population[representatives[sid]], {gid: population[gid] for gid in members[sid]})


class DistanceMatrix:
    """All pairwise ``GridGenome.distance`` values of a set of genomes, computed at once on dense gene
    matrices (one row of numpy work per genome instead of one call per pair). Same values up to the
    summation order (a few ulp), so a run with it is not bit-identical to one without it.
    Called like neat-python's ``GenomeDistanceCache``: ``distances(genome0, genome1)``."""

    def __init__(self, genomes: list, config) -> None:
        self.index: dict[int, int] = {}
        uniq = []
        for g in genomes:
            if id(g) not in self.index:
                self.index[id(g)] = len(uniq)
                uniq.append(g)
        self.genomes = uniq  # keeps the objects alive, so their ids stay theirs
        arrs = [g.arrays() for g in uniq]
        n = len(uniq)
        coeff, disjoint_coeff = config.compatibility_weight_coefficient, config.compatibility_disjoint_coefficient
        # links: weight (0 where absent), enabled flag, presence
        ckeys = np.unique(np.concatenate([a[4] for a in arrs])) if n else np.zeros(0, np.int64)
        w = np.zeros((n, len(ckeys)))
        e = np.zeros((n, len(ckeys)))
        cp = np.zeros((n, len(ckeys)), dtype=bool)
        # nodes: bias, response, time constant, activation and aggregation codes, presence
        nkeys = np.unique(np.concatenate([a[0] for a in arrs])) if n else np.zeros(0, np.int64)
        nv = np.zeros((n, len(nkeys), 3))
        act = np.full((n, len(nkeys)), -1, dtype=np.int64)
        agg = np.full((n, len(nkeys)), -1, dtype=np.int64)
        npres = np.zeros((n, len(nkeys)), dtype=bool)
        for i, (nk, nvals, _, nc, code, cv) in enumerate(arrs):
            pos = np.searchsorted(ckeys, code)
            w[i, pos], e[i, pos], cp[i, pos] = cv[:, 0], cv[:, 1], True
            pos = np.searchsorted(nkeys, nk)
            nv[i, pos], npres[i, pos] = nvals, True
            act[i, pos], agg[i, pos] = nc[:, 0], nc[:, 1]
        self.coeff, self.disjoint_coeff = coeff, disjoint_coeff
        self.w, self.e, self.cp, self.nv, self.act, self.agg, self.npres = w, e, cp, nv, act, agg, npres
        self.ccount, self.ncount = cp.sum(axis=1), npres.sum(axis=1)
        self.rows: dict[int, np.ndarray] = {}

    def row(self, i: int) -> np.ndarray:
        """Distances of genome ``i`` to all genomes (computed when first asked: speciation needs the
        rows of the species' representatives only)."""
        d = self.rows.get(i)
        if d is not None:
            return d
        coeff, disjoint_coeff = self.coeff, self.disjoint_coeff
        npres, nv, act, agg, ncount = self.npres, self.nv, self.act, self.agg, self.ncount
        both = npres[i] & npres
        common = both.sum(axis=1)
        diff = (np.abs(nv[i] - nv).sum(axis=2) * both).sum(axis=1)
        diff += ((act[i] != act) & both).sum(axis=1) + ((agg[i] != agg) & both).sum(axis=1)
        size = np.maximum(ncount[i], ncount)
        d = np.where(
            size > 0, (diff * coeff + disjoint_coeff * (ncount[i] + ncount - 2 * common)) / np.maximum(size, 1), 0
        )
        cp, w, e, ccount = self.cp, self.w, self.e, self.ccount
        both = cp[i] & cp
        common = both.sum(axis=1)
        diff = (np.abs(w[i] - w) * both).sum(axis=1) + ((e[i] != e) & both).sum(axis=1)
        size = np.maximum(ccount[i], ccount)
        d = d + np.where(
            size > 0, (diff * coeff + disjoint_coeff * (ccount[i] + ccount - 2 * common)) / np.maximum(size, 1), 0
        )
        self.rows[i] = d
        return d

    def __call__(self, genome0, genome1) -> float:
        i, j = self.index[id(genome0)], self.index[id(genome1)]
        if j in self.rows and i not in self.rows:
            return float(self.rows[j][i])
        return float(self.row(i)[j])


class ThesisReproduction(neat.DefaultReproduction):
    """neat-python's reproduction with MultiNEAT's CrossoverRate, OverallMutationRate,
    YoungAgeFitnessBoost and OldAgePenalty (each can be switched off with the value 1.0), and as options
    MultiNEAT's offspring counts (``species_offspring``) and parent selection (``parent_selection``,
    ``tournament_size``); their defaults are neat-python's, with its random draws."""

    @classmethod
    def parse_config(cls, param_dict):
        return DefaultClassConfig(
            param_dict,
            [
                ConfigParameter("elitism", int),
                ConfigParameter("survival_threshold", float),
                ConfigParameter("min_species_size", int),
                ConfigParameter("crossover_rate", float),
                ConfigParameter("overall_mutation_rate", float),
                ConfigParameter("young_age_threshold", int),
                ConfigParameter("young_age_fitness_boost", float),
                ConfigParameter("old_age_threshold", int),
                ConfigParameter("old_age_penalty", float),
                ConfigParameter("one_mutation_per_baby", bool, False),
                ConfigParameter("mutate_weights_prob", float, 0.9),
                ConfigParameter("mutate_traits_prob", float, 0.0),
                ConfigParameter("species_offspring", str, "neat-python"),
                ConfigParameter("parent_selection", str, "neat-python"),
                ConfigParameter("tournament_size", int, 4),
            ],
            "ThesisReproduction",
        )

    def age_factor(self, species, generation: int) -> float:
        c = self.reproduction_config
        age = generation - species.created
        if age < c.young_age_threshold:
            return c.young_age_fitness_boost
        if age > c.old_age_threshold:
            return c.old_age_penalty
        return 1.0

    def reproduce(self, config, species, pop_size, generation):
        """DefaultReproduction.reproduce, with the species' adjusted fitness scaled by age and each
        baby made by crossover (then maybe mutated) or by mutating a copy of one parent."""
        c = self.reproduction_config
        config.genome_config.innovation_tracker = self.innovation_tracker
        self.innovation_tracker.reset_generation()
        all_fitnesses, remaining = [], []
        for sid, s, stagnant in self.stagnation.update(species, generation):
            if stagnant:
                self.reporters.species_stagnant(sid, s)
            else:
                all_fitnesses.extend(m.fitness for m in s.members.values())
                remaining.append(s)
        if not remaining:
            species.species = {}
            return {}
        min_size = max(c.min_species_size, c.elitism)
        if c.species_offspring == "multineat":
            spawn_amounts = self.multineat_spawn(remaining, generation, pop_size, min_size)
        else:
            lo, hi = min(all_fitnesses), max(all_fitnesses)
            span = max(1.0, hi - lo)
            for s in remaining:
                s.adjusted_fitness = (mean(m.fitness for m in s.members.values()) - lo) / span
                s.adjusted_fitness *= self.age_factor(s, generation)
            spawn_amounts = self.compute_spawn(
                [s.adjusted_fitness for s in remaining], [len(s.members) for s in remaining], pop_size, min_size
            )
        spawn_amounts = self._adjust_spawn_exact(spawn_amounts, pop_size, min_size)
        new_population = {}
        species.species = {}
        for spawn, s in zip(spawn_amounts, remaining, strict=True):
            spawn = max(spawn, c.elitism)
            old = sorted(s.members.items(), reverse=True, key=lambda x: (x[1].fitness, x[0]))
            s.members = {}
            species.species[s.key] = s
            for gid, g in old[: c.elitism]:
                new_population[gid] = g
                spawn -= 1
            if c.parent_selection == "multineat":
                parents = old
                pick, mate = functools.partial(self.multineat_parent, old), functools.partial(self.multineat_mate, old)
            else:
                parents = old[: max(2, int(math.ceil(c.survival_threshold * len(old))))]
                pick, mate = functools.partial(random.choice, parents), functools.partial(other_parent, parents)
            for _ in range(max(0, spawn)):
                p1_id, p1 = pick()
                gid = next(self.genome_indexer)
                child = config.genome_type(gid)
                if len(parents) > 1 and random.random() < c.crossover_rate:
                    p2_id, p2 = mate(p1_id)
                    child.configure_crossover(p1, p2, config.genome_config)
                    if random.random() < c.overall_mutation_rate:
                        self.mutate_baby(child, config.genome_config)
                else:
                    p2_id = p1_id
                    child.configure_crossover(p1, p1, config.genome_config)
                    self.mutate_baby(child, config.genome_config)
                new_population[gid] = child
                self.ancestors[gid] = (p1_id, p2_id)
        return new_population

    def multineat_parent(self, ranked: list) -> tuple:
        """A parent as MultiNEAT picks one (``Species::GetIndividual``, mid-2017): from ``ranked`` (a
        species' members, fittest first) the fittest of 1 + ``tournament_size`` uniform draws among the
        first ``floor(survival_threshold * n + 1) + 1``; of two members either at even odds; of one, it."""
        n = len(ranked)
        if n <= 2:
            return ranked[0] if n == 1 else ranked[int(random.random() >= 0.5)]
        top = min(n - 1, int(math.floor(self.reproduction_config.survival_threshold * n + 1.0)))
        chosen = random.randint(0, top)
        for _ in range(self.reproduction_config.tournament_size):
            other = random.randint(0, top)
            if ranked[other][1].fitness > ranked[chosen][1].fitness:
                chosen = other
        return ranked[chosen]

    def multineat_mate(self, ranked: list, mom_id: int) -> tuple:
        """The second parent of a crossover as MultiNEAT picks it within a species: drawn again up to three
        times while it is the first parent (AllowClones = true, the thesis's value, checks identity only)."""
        dad = self.multineat_parent(ranked)
        for _ in range(3):
            if dad[0] != mom_id:
                break
            dad = self.multineat_parent(ranked)
        return dad

    def multineat_spawn(self, remaining, generation: int, pop_size: int, min_size: int) -> list[int]:
        """Offspring per species as MultiNEAT counts them (``Species::AdjustFitness``,
        ``Population::CountOffspring``): a member's fitness, raised to 0.0001 where it is not positive and
        scaled by its species' age factor, divided by the species' size, summed over the species, so a
        species' share is its age-scaled mean fitness, without neat-python's shift by the lowest fitness
        and without its halfway step from the previous sizes."""
        shares = []
        for s in remaining:
            s.adjusted_fitness = mean(max(m.fitness, 1e-4) for m in s.members.values()) * self.age_factor(s, generation)
            shares.append(s.adjusted_fitness)
        total = sum(shares)
        return [max(min_size, round(pop_size * a / total)) for a in shares]

    def mutate_baby(self, child, genome_config) -> None:
        """neat-python mutates weights and structure together; with ``one_mutation_per_baby`` a
        roulette over MutateAddNeuronProb, MutateAddLinkProb, MutateWeightsProb and
        ``mutate_traits_prob`` picks one kind, as MultiNEAT does, so a baby with a new neuron keeps its
        parent's weights. ``mutate_traits_prob`` is MultiNEAT's MutateNeuronTraitsProb +
        MutateLinkTraitsProb + MutateGenomeTraitsProb: our genomes have no traits, and a baby that
        draws a trait mutation stays as it is, as in MultiNEAT of mid-2017 (the thesis's version:
        ``Species::MutateGenome`` counts a trait mutation without traits as done; its defaults, 1.0
        each, are the thesis's Appendix B values)."""
        c = self.reproduction_config
        if not c.one_mutation_per_baby:
            child.mutate(genome_config)
            return
        child.changed()
        weights = [genome_config.node_add_prob, genome_config.conn_add_prob, c.mutate_weights_prob]
        total = sum(weights) + c.mutate_traits_prob
        if total <= 0:
            return
        r = random.random() * total
        if r < weights[0]:
            child.mutate_add_node(genome_config)
        elif r < weights[0] + weights[1]:
            child.mutate_add_connection(genome_config)
        elif r < sum(weights):
            child.mutate_genes(genome_config)


def other_parent(parents: list, first_id: int) -> tuple:
    """neat-python's second parent of a crossover: any of ``parents`` but the first, uniformly."""
    return random.choice([p for p in parents if p[0] != first_id])


RULES = ("neat-python", "multineat")
"""Whose rule an option of ours follows (weight_mutation, species_offspring, parent_selection): neat-python's, the
default, or MultiNEAT's of mid-2017."""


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

    @classmethod
    def parse_config(cls, param_dict):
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
        severe = float(param_dict.pop("weight_severe_prob", "0.25"))  # all three checked by _parse
        average = float(param_dict.pop("weight_average_prob", "0.0"))
        config = super().parse_config(param_dict)
        config.output_activation = output_activation or None
        config.weight_mutation, config.weight_severe_prob = weight_mutation, severe
        config.weight_average_prob = average
        config.rng = np.random.default_rng(0)
        return config

    @classmethod
    def write_config(cls, f, config):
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

    def link_arrays(self):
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

    def configure_new(self, config):
        """neat-python's initial genome; with ``weight_mutation = multineat`` its weights are redrawn as
        MultiNEAT draws a start population's (``Randomize_LinkWeights``: :func:`multineat_weights`)."""
        self.changed()
        super().configure_new(config)
        if config.weight_mutation == "multineat" and self.connections:
            genes = list(self.connections.values())
            for gene, weight in zip(genes, multineat_weights(config.rng, len(genes), config).tolist(), strict=True):
                gene.weight = weight

    def add_connection(self, *args, **kwargs):
        self.changed()
        return super().add_connection(*args, **kwargs)

    def configure_crossover(self, genome1, genome2, config):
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

    def mutate(self, config):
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

    def arrays(self):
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

    def node_arrays(self):
        """Sorted node keys, their (bias, response, time constant), (activation, aggregation) names and
        codes of those names (equal names, equal codes)."""
        nk = np.fromiter(sorted(self.nodes), dtype=np.int64, count=len(self.nodes))
        nodes = [self.nodes[k] for k in nk.tolist()]
        nv = np.array([[n.bias, n.response, n.time_constant] for n in nodes], dtype=np.float64).reshape(-1, 3)
        names = [(n.activation, n.aggregation) for n in nodes]
        codes = np.array([[name_code(a), name_code(b)] for a, b in names], dtype=np.int64).reshape(-1, 2)
        return nk, nv, names, codes

    def distance(self, other, config):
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
    def connections(self):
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

    def size(self):
        return len(self.nodes), int(self.en.sum())

    # -- creation and crossover ------------------------------------------------------------------
    def configure_new(self, config):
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

    def configure_crossover(self, genome1, genome2, config):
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

    def add_connection(self, config, input_key, output_key, weight, enabled, innovation=None):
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

    def mutate_add_node(self, config):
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

    def mutate_add_connection(self, config):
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

    def mutate_delete_node(self, config):
        available = [k for k in self.nodes if k not in config.output_keys]
        if not available:
            return -1
        del_key = random.choice(available)
        keep = (self.src != del_key) & (self.dst != del_key)
        self.set_links(self.src[keep], self.dst[keep], self.inn[keep], self.w[keep], self.en[keep])
        del self.nodes[del_key]
        return del_key

    def mutate_delete_connection(self):
        if len(self.src):
            keep = np.ones(len(self.src), dtype=bool)
            keep[random.choice(range(len(self.src)))] = False
            self.set_links(self.src[keep], self.dst[keep], self.inn[keep], self.w[keep], self.en[keep])

    # -- distance --------------------------------------------------------------------------------
    def arrays(self):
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


GENOME_TYPE = GridGenome
"""The genome class configs are made with (a test sets :class:`ObjectGenome`, renamed GridGenome for the
config's section, to compare the two)."""

SECTION_CLASSES = {
    "GridGenome": GridGenome,
    "DynamicSpeciesSet": DynamicSpeciesSet,
    "DefaultStagnation": neat.DefaultStagnation,
    "ThesisReproduction": ThesisReproduction,
}
SECTIONS = ("NEAT", *SECTION_CLASSES)


def shipped_config_path(package: str, name: str) -> Path:
    """A NEAT config file shipped in ``package``'s ``data`` folder (the grid's ``thesis.cfg`` and
    ``fast.cfg``, the highway's ``neat.cfg``)."""
    return Path(str(resources.files(package) / "data" / name))


def read_config_file(path: Path) -> configparser.ConfigParser:
    """Read a config file; a missing file, a file that is not INI, or a missing or unknown section is one
    sentence. Keys are checked by :func:`load_config` against what neat-python reads."""
    if not path.is_file():
        raise NavtacticError(f"NEAT config {path} does not exist.")
    parser = configparser.ConfigParser()
    try:
        parser.read(path, encoding="utf-8")
    except (configparser.Error, UnicodeDecodeError) as exc:
        raise NavtacticError(f"NEAT config {path} is not an INI file ({exc.__class__.__name__}).") from None
    missing = [s for s in SECTIONS if not parser.has_section(s)]
    if missing:
        raise NavtacticError(f"NEAT config {path} has no [{missing[0]}] section.")
    extra = sorted(set(parser.sections()) - set(SECTIONS))
    if extra:
        raise NavtacticError(f"NEAT config {path} has unknown section(s): {', '.join(extra)}.")
    return parser


def load_config(
    path: Path, num_inputs: int, overrides: dict[str, dict[str, str]] | None = None, num_outputs: int = 4
) -> neat.Config:
    """Load and check a neat-python config for a task with ``num_inputs`` inputs and ``num_outputs``
    outputs (the grid: 4, up, down, left, right).

    ``overrides`` maps section -> key -> value (strings
    as in the file, ``--neat-set``), applied before parsing.
    """
    path = Path(path)
    parser = read_config_file(path)
    given = set()
    for section, items in (overrides or {}).items():
        if section not in SECTIONS:
            raise NavtacticError(f"unknown NEAT config section {section!r}; choose one of {', '.join(SECTIONS)}.")
        for key, value in items.items():
            parser[section][key] = str(value)
            given.add((section, key))
    return _parse(parser, str(path), num_inputs, given, num_outputs)


def config_from_text(text: str, num_inputs: int, where: str, num_outputs: int = 4) -> neat.Config:
    """A config from its resolved text (:func:`config_text`), as checkpoints keep it."""
    parser = configparser.ConfigParser()
    try:
        parser.read_string(text)
    except configparser.Error as exc:
        raise NavtacticError(f"{where}: its NEAT config is not an INI text ({exc.__class__.__name__}).") from None
    return _parse(parser, where, num_inputs, set(), num_outputs)


def _parse(
    parser: configparser.ConfigParser, where: str, num_inputs: int, given: set, num_outputs: int = 4
) -> neat.Config:
    """Our checks of the task's needs, then neat-python's own parsing, then unknown keys."""
    g = parser["GridGenome"]
    try:
        inputs, outputs = int(g.get("num_inputs", "")), int(g.get("num_outputs", ""))
    except ValueError:
        raise NavtacticError(f"NEAT config {where}: num_inputs and num_outputs must be integers.") from None
    if inputs != num_inputs or outputs != num_outputs:
        what = "4 outputs (up, down, left, right)" if num_outputs == 4 else f"{num_outputs} outputs"
        raise NavtacticError(
            f"NEAT config {where} has {inputs} inputs and {outputs} outputs, but this task "
            f"needs {num_inputs} inputs and {what}."
        )
    if g.get("feed_forward", "").strip().lower() not in ("true", "1", "yes", "on"):
        raise NavtacticError(
            f"NEAT config {where}: the NEAT learners evolve feed-forward networks only "
            f"(feed_forward = True; the thesis used RecurrentProb = 0)."
        )
    aggregations = g.get("aggregation_options", "").split()
    if aggregations != ["sum"]:
        raise NavtacticError(
            f"NEAT config {where}: the batched evaluator supports the 'sum' aggregation only, "
            f"not {' '.join(aggregations) or 'none'}."
        )
    from navtactic.learn.neat.evaluator import ACTIVATIONS

    bad = [
        a
        for a in g.get("activation_options", "").split() + g.get("output_activation", "").split()
        if a not in ACTIVATIONS
    ]
    if bad:
        raise NavtacticError(
            f"NEAT config {where}: unknown activation(s) {', '.join(bad)}; "
            f"choose from {', '.join(sorted(ACTIVATIONS))}."
        )
    for section, key, default, high, what in (
        ("ThesisReproduction", "mutate_traits_prob", "0", math.inf, "a number of at least 0"),
        ("ThesisReproduction", "tournament_size", "4", math.inf, "a number of at least 0"),
        ("GridGenome", "weight_severe_prob", "0.25", 1.0, "a probability (0 to 1)"),
        ("GridGenome", "weight_average_prob", "0.0", 1.0, "a probability (0 to 1)"),
    ):
        try:
            value = float(parser.get(section, key, fallback=default))
        except ValueError:
            value = math.nan
        if not 0.0 <= value <= high:
            raise NavtacticError(f"NEAT config {where}: {key} must be {what}.")
    for section, key in (
        ("ThesisReproduction", "species_offspring"),
        ("ThesisReproduction", "parent_selection"),
        ("GridGenome", "weight_mutation"),
    ):
        value = parser.get(section, key, fallback=RULES[0]).strip()
        if value not in RULES:
            raise NavtacticError(f"NEAT config {where}: {key} must be one of {', '.join(RULES)}, not {value!r}.")
    with tempfile.TemporaryDirectory() as d:
        file = Path(d) / "config.cfg"
        with file.open("w", encoding="utf-8") as f:
            parser.write(f)
        try:
            config = neat.Config(GENOME_TYPE, ThesisReproduction, DynamicSpeciesSet, neat.DefaultStagnation, str(file))
            _probe(config)
        except Exception as exc:
            if not _raised_by_neat_python(exc):
                raise  # a bug of ours, not a bad value
            text = " ".join(str(exc).split()) or exc.__class__.__name__
            raise NavtacticError(f"NEAT config {where} is not valid for neat-python: {text.rstrip('.')}.") from None
    # neat-python ignores unknown keys in the genome section: a key it does not write back is unknown
    known = configparser.ConfigParser()
    known.read_string(config_text(config))
    for section in SECTIONS:
        unknown = sorted(set(parser[section]) - set(known[section]))
        if unknown:
            first = unknown[0]
            if (section, first) in given:
                raise NavtacticError(f"unknown NEAT parameter {section}.{first}.")
            raise NavtacticError(f"NEAT config {where} has unknown key(s) in [{section}]: {', '.join(unknown)}.")
    return config


def _probe(config: neat.Config) -> None:
    """Make one genome and mutate it: some values (init types, options) are only read then. The probe
    draws from its own random states and leaves the config as it was."""
    gc = config.genome_config
    gc.innovation_tracker = neat.innovation.InnovationTracker()
    try:
        with RunRandom(0).active():
            probe = config.genome_type(0)
            probe.configure_new(gc)
            probe.mutate(gc)
    finally:
        gc.innovation_tracker, gc.node_indexer, gc.rng = None, None, np.random.default_rng(0)


def _raised_by_neat_python(exc: BaseException) -> bool:
    """Whether the innermost frame of navtactic or neat-python that ``exc`` passed through is
    neat-python's: neat-python reports bad values with bare Exception, RuntimeError, AssertionError or
    ValueError, which cannot be told from our own bugs by their type."""
    ours, theirs = Path(__file__).resolve().parents[2], Path(neat.__file__).resolve().parent
    verdict = False
    tb = exc.__traceback__
    while tb is not None:
        file = Path(tb.tb_frame.f_code.co_filename).resolve()
        if file.is_relative_to(theirs):
            verdict = True
        elif file.is_relative_to(ours):
            verdict = False
        tb = tb.tb_next
    return verdict


def config_text(config: neat.Config) -> str:
    """The resolved configuration as neat-python writes it (for the sidecar and checkpoints)."""
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "c.cfg"
        config.save(str(p))
        return p.read_text(encoding="utf-8")
