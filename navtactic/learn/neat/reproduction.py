"""NEAT reproduction with MultiNEAT's rates per baby, age-dependent species fitness, offspring and parents.

neat-python has no crossover or mutation rates per baby and no age-dependent species fitness; MultiNEAT
(the thesis's library, Appendix B) has: :class:`ThesisReproduction` adds them (the
``[ThesisReproduction]`` section of a config), and MultiNEAT's offspring counts and parent selection as
options.
"""

from __future__ import annotations

import functools
import math
import random

import neat
from neat.config import ConfigParameter, DefaultClassConfig
from neat.math_util import mean


class ThesisReproduction(neat.DefaultReproduction):
    """neat-python's reproduction with MultiNEAT's CrossoverRate, OverallMutationRate,
    YoungAgeFitnessBoost and OldAgePenalty (each can be switched off with the value 1.0), and as options
    MultiNEAT's offspring counts (``species_offspring``) and parent selection (``parent_selection``,
    ``tournament_size``); their defaults are neat-python's, with its random draws."""

    @classmethod
    def parse_config(cls, param_dict: dict[str, str]) -> DefaultClassConfig:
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

    def reproduce(
        self, config: neat.Config, species: neat.DefaultSpeciesSet, pop_size: int, generation: int
    ) -> dict[int, neat.DefaultGenome]:
        """DefaultReproduction.reproduce, with the species' adjusted fitness scaled by age and each
        baby made by crossover (then maybe mutated) or by mutating a copy of one parent."""
        c = self.reproduction_config
        config.genome_config.innovation_tracker = self.innovation_tracker
        self.innovation_tracker.reset_generation()
        all_fitnesses: list[float] = []
        remaining: list[neat.species.Species] = []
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
