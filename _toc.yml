# Table of contents (Jupyter Book 1.x, format jb-book).
format: jb-book
root: book/intro
parts:
  - caption: Data
    chapters:
      - file: book/01_terrain
      - file: book/02_simulation
      - file: book/03_labelling
      - file: book/04_gazebo
  - caption: Learning
    chapters:
      - file: book/05_classifiers
  - caption: Maps
    chapters:
      - file: book/06_real_maps
      - file: book/07_cost
  - caption: Planning
    chapters:
      - file: book/08_planning
  - caption: Robots
    chapters:
      - file: book/09_another_robot
  - caption: Interfaces
    chapters:
      - file: book/10_ros
