site_name: RLBasics
site_description: Textbook RL environments with their exact models and exact solvers
repo_url: https://github.com/rlbasics/rlbasics
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
plugins:
  - search
  - gen-files:
      scripts:
        - docs/gen_pages.py
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.arithmatex:
      generic: true
exclude_docs: |
  gen_pages.py
nav:
  - Home: index.md
  - Quick start: quickstart.md
  - Environments:
      - Overview: environments.md
      - One page each: envs/index.md
      - envs/gridworld.md
      - envs/robotroom.md
      - envs/cliffroom.md
      - envs/recyclingrobot.md
      - envs/threestatemdp.md
      - envs/tictactoe.md
      - envs/karmedbandit.md
      - envs/linearquadratic.md
  - Guides:
      - Models and solvers: guides/using.md
      - Judge your own learner: guides/judge.md
      - Your own map: guides/own-map.md
      - Tabular learners: guides/tabular-learners.md
      - SB3 against the optimum: guides/sb3.md
      - The 10-armed testbed: guides/bandit.md
      - The LQ system: guides/lq.md
      - Géron's MDP and chain: guides/geron.md
      - Géron's REINFORCE: guides/reinforce.md
      - Tic-tac-toe: guides/tic-tac-toe.md
      - Sweeps and reports: guides/sweeps.md
      - Large rooms: guides/large-rooms.md
      - Vector envs: guides/vector-envs.md
      - Using the ids from other libraries: guides/other-libraries.md
      - Your own training loop: guides/own-training-loop.md
      - rl-zoo3 scripts on these ids: guides/rl-zoo.md
  - Glossary: glossary.md
  - API reference:
      - rl_envs: api/rl_envs.md
      - baselines: api/baselines.md
  - Where the sources disagree: sources-disagree.md
  - Performance: performance.md
  - What the tests pin: tests-pin.md
  - The lecture decks: decks.md
  - Layout: layout.md
