-- wrk script: GET /v1/submaps for random 20 m boxes inside the square that
-- `storage_bench --make-atlas PATH N` fills (side sqrt(100 N) m).
local side = tonumber(os.getenv("TA_SIDE_M") or "1000")
local token = os.getenv("TA_TOKEN") or ""
local counter = 0

function setup(thread)
  counter = counter + 1
  thread:set("seed", counter)
end

function init(args)
  math.randomseed(seed or 1)
  if token ~= "" then wrk.headers["Authorization"] = "Bearer " .. token end
end

function request()
  local x = math.random() * (side - 20)
  local y = math.random() * (side - 20)
  return wrk.format("GET", string.format("/v1/submaps?bbox=%.2f,%.2f,%.2f,%.2f&limit=100", x, y, x + 20, y + 20))
end
