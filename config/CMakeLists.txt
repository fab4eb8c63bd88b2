# config loader
