# SQLite file under results/ (WAL; safe for several processes on one machine).
# For several hosts use PostgreSQL: db.url=postgresql+psycopg://user:pw@host/dbname
name: sqlite
url: sqlite:///${results_dir}/lunarexp.db
